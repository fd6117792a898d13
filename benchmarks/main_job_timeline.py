"""Where the main job's wall time goes: its stages on one clock, and the output thread's CPU.

    python benchmarks/main_job_timeline.py [OUT_DIR]

Runs ``pfdem run examples/indentation.toml --out OUT_DIR --force --no-progress`` in this
process (as the ``pfdem`` command does: :func:`pfdem.cli.console_main`) with the runner's
stages wrapped, then prints, from the interpreter's start: the end of ``pfdem.cli``'s import,
the run's imports, the scenario's build (numba's first cached call falls in it), the
stepping, the hand-over of the record to the figure process, the wait for the last queued
files, the wait for the figures, and the CPU time of each kind of write of the output
thread (``pfdem.io.background``: with the GIL held, it is time the stepping waits for).
"""

from __future__ import annotations

import collections
import sys
import time

T0 = time.perf_counter()
MARKS: list[tuple[str, float]] = []


def mark(name: str) -> None:
    MARKS.append((name, time.perf_counter() - T0))


def wrap(owner: object, attr: str, label: str) -> None:
    original = getattr(owner, attr)

    def wrapped(*args: object, **kwargs: object) -> object:
        mark(f"{label} start")
        try:
            return original(*args, **kwargs)
        finally:
            mark(f"{label} end")

    setattr(owner, attr, wrapped)


def _wrap_the_run() -> dict[str, object]:
    """Wrap the runner's stages and the output thread's writes (after the run's imports, which
    the command makes once its figure process has started)."""
    import pfdem.driver.runner as runner
    import pfdem.driver.simulation as simulation
    import pfdem.io.background as background
    from pfdem.driver.figure_step import FigureStep

    mark("run's imports done")
    wrap(runner, "build_scenario", "scenario build")
    wrap(simulation.Simulation, "run", "stepping")
    wrap(FigureStep, "start", "figures handed over")
    wrap(simulation.Simulation, "wait_for_files", "wait for the last files")
    wrap(FigureStep, "finish", "wait for the figures")
    cpu: dict[str, float] = collections.defaultdict(float)
    count: collections.Counter[str] = collections.Counter()
    submit = background.BackgroundWrites.submit

    def timed_submit(self, fn, *args, key=None):  # type: ignore[no-untyped-def]
        name = getattr(fn, "__qualname__", repr(fn))

        def timed(*a):  # type: ignore[no-untyped-def]
            start = time.thread_time()
            try:
                return fn(*a)
            finally:
                cpu[name] += time.thread_time() - start
                count[name] += 1

        return submit(self, timed, *args, key=key)

    background.BackgroundWrites.submit = timed_submit  # type: ignore[method-assign]
    return {"cpu": cpu, "count": count}


def main(out: str) -> None:
    import pfdem.cli as cli

    mark("pfdem.cli imported")
    writes: dict[str, object] = {}
    run_command = cli._run_command

    def timed_run_command(args):  # type: ignore[no-untyped-def]
        mark("figure process started (where a second core is free)")
        writes.update(_wrap_the_run())
        return run_command(args)

    cli._run_command = timed_run_command
    sys.argv = ["pfdem", "run", "examples/indentation.toml", "--out", out, "--force"]
    sys.argv.append("--no-progress")
    cli.console_main()
    mark("command done")
    previous = 0.0
    for name, t in MARKS:
        print(f"{t:7.3f} s  (+{t - previous:6.3f})  {name}")
        previous = t
    cpu, count = writes["cpu"], writes["count"]
    for name, seconds in sorted(cpu.items(), key=lambda item: -item[1]):  # type: ignore[attr-defined]
        print(f"output thread: {1e3 * seconds:7.1f} ms CPU in {count[name]:3d} x {name}")  # type: ignore[index]


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "runs/timeline")
