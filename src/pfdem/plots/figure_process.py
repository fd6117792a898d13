"""Draw a run's figures in a child interpreter that starts with the run.

``pfdem run`` spends about a second importing matplotlib and loading its fonts before it
can draw, and the drawing itself is pure Python. :class:`FigureProcess` starts a child
interpreter (``python -m pfdem.plots.figure_process``) at the beginning of the command,
before the run's own numba and scipy imports (:func:`start_early`, called by ``pfdem run``;
the runner takes it with :func:`take_early`, or starts one itself); while the parent imports,
builds the scenario and steps, the child imports matplotlib and draws a small figure into
memory (fonts, the Agg canvas), then reads the scenario's name from its standard input
(:meth:`FigureProcess.prepare`, once the parent has read the config), imports that scenario's
figure module and waits. At the end of the run the parent sends it the run folder and the
:class:`~pfdem.io.run_data.RunRecord` (pickled) and the child draws with the same
:func:`~pfdem.plots.run_figures.draw_finished_run` as the parent would, so the figures are
byte-identical. Where the parent's thread policy counts two usable cores at the hand-over
(:func:`~pfdem.thread_policy.usable_cores`; the parent only waits for files then) the child
forks a second drawer and the two split the figures (:mod:`pfdem.plots.drawers`), else it
draws them alone. The parent process never imports matplotlib.
:meth:`FigureProcess.start_drawing` hands the record over from a thread and returns at once
(the parent waits for the run's last files meanwhile); :meth:`FigureProcess.finish_drawing`
waits for the figures.

If the run stops before its end, :meth:`FigureProcess.close` closes the child's input: the
child reads an end of file and exits without drawing (a child never told its scenario is
killed: it has nothing to finish). The child ignores Ctrl-C (the parent handles it and closes
the child). A failure in the child is raised in the parent as :class:`FigureProcessError`
with the child's error output.
"""

from __future__ import annotations

import gc
import json
import os
import pickle
import signal
import subprocess
import sys
import threading
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # not imported: pfdem run starts this process before numpy is imported
    from pfdem.io.run_data import RunRecord

CHILD_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Set for the child: numpy's BLAS then starts no thread pool at import (the figures need
none), so the child has one thread and may fork a second drawer (:mod:`pfdem.plots.drawers`)."""

CLOSE_TIMEOUT_S = 10.0
"""How long :meth:`FigureProcess.close` waits for the child to exit before killing it."""


class FigureProcessError(RuntimeError):
    """The figure process failed (its error output is in the message)."""


class FigureProcess:
    """A child interpreter, ready to draw the figures of ``scenario`` (see the module); with
    None, told the scenario later by :meth:`prepare`."""

    def __init__(self, scenario: str | None = None) -> None:
        self.scenario: str | None = None
        # the same pfdem as this process's, wherever it was imported from
        source = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [source, env.get("PYTHONPATH")]))
        env.update(CHILD_ENVIRONMENT)
        self._child: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-m", "pfdem.plots.figure_process"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
        )
        from pfdem.thread_policy import count_as_own

        count_as_own(self._child.pid)  # its imports are this run's work, not another's load
        self._drawing: _Exchange | None = None
        self.drawers = 0
        """How many processes drew the figures (1 or 2), once :meth:`finish_drawing` returned."""
        if scenario is not None:
            self.prepare(scenario)

    def prepare(self, scenario: str) -> None:
        """Tell the child the scenario whose figures it will draw (it imports their module)."""
        if self._child is None or self._child.stdin is None or self.scenario is not None:
            raise FigureProcessError("the figure process cannot take a scenario now")
        self.scenario = scenario
        try:
            self._child.stdin.write(scenario.encode() + b"\n")
            self._child.stdin.flush()
        except BrokenPipeError:  # the child has died: draw() reports its error output
            pass

    def draw(
        self, run_dir: str | Path, record: RunRecord | None, drawers: int | None = None
    ) -> list[Path]:
        """Draw the figures of the run in ``run_dir`` from ``record`` (from the folder when
        None) in the child; returns the files written. The child exits afterwards."""
        self.start_drawing(run_dir, record, drawers)
        return self.finish_drawing()

    def start_drawing(
        self, run_dir: str | Path, record: RunRecord | None, drawers: int | None = None
    ) -> None:
        """Hand the run over to the child (from a thread) and return at once; the figures
        are on disk when :meth:`finish_drawing` returns. ``drawers``: 2 to split the figures
        between two processes, 1 for one; None: 2 where
        :func:`~pfdem.thread_policy.usable_cores` counts two cores now."""
        child = self._child
        if child is None:
            raise FigureProcessError("the figure process has already been used or closed")
        self._child = None
        if drawers is None:
            from pfdem.thread_policy import usable_cores

            drawers = 2 if usable_cores() >= 2 else 1
        payload = pickle.dumps((str(run_dir), record, drawers), protocol=pickle.HIGHEST_PROTOCOL)
        self._drawing = _Exchange(child, payload)

    def finish_drawing(self) -> list[Path]:
        """Wait for the figures that :meth:`start_drawing` asked for; returns the files."""
        exchange, self._drawing = self._drawing, None
        if exchange is None:
            raise FigureProcessError("the figure process was not asked to draw")
        try:
            out, err = exchange.result()
        except BaseException:
            exchange.stop()
            raise
        child = exchange.child
        if child.returncode != 0:
            tail = "\n".join(err.decode(errors="replace").strip().splitlines()[-12:])
            raise FigureProcessError(
                f"the figure process (python -m pfdem.plots.figure_process, scenario "
                f"{self.scenario}) exited with status {child.returncode}:\n{tail}"
            )
        if err.strip():
            sys.stderr.write(err.decode(errors="replace"))
        result = json.loads(out.decode())
        self.drawers = int(result["drawers"])
        return [Path(p) for p in result["written"]]

    def close(self) -> None:
        """Stop the child without drawing (no-op after :meth:`draw`); a drawing started and
        not waited for is stopped (the run failed after handing it over)."""
        exchange, self._drawing = self._drawing, None
        if exchange is not None:
            exchange.stop()
        child, self._child = self._child, None
        if child is None:
            return
        if self.scenario is None:  # still importing, nothing to finish: no need to wait
            child.kill()
            child.communicate()
            return
        try:
            child.communicate(b"", timeout=CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            child.kill()
            child.communicate()

    def __enter__(self) -> FigureProcess:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class _Exchange:
    """``child.communicate(payload)`` in a thread: the payload written, the output read."""

    def __init__(self, child: subprocess.Popen[bytes], payload: bytes) -> None:
        self.child = child
        self._payload = payload
        self._output: tuple[bytes, bytes] | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._talk, name="pfdem-figures", daemon=True)
        self._thread.start()

    def _talk(self) -> None:
        try:
            self._output = self.child.communicate(self._payload)
        except BaseException as exc:  # raised in the caller by result()
            self._error = exc

    def result(self) -> tuple[bytes, bytes]:
        """The child's (stdout, stderr) once it has exited."""
        self._thread.join()
        if self._error is not None:
            raise self._error
        assert self._output is not None
        return self._output

    def stop(self) -> None:
        """Kill the child and wait for the thread."""
        self.child.kill()
        self._thread.join()
        self.child.wait()


def import_figure_modules() -> None:
    """Import matplotlib and the drawing code out of the cyclic garbage collector (they live
    to the end; :func:`pfdem.frozen_imports.imports_frozen`)."""
    from pfdem.frozen_imports import imports_frozen

    with imports_frozen():
        import pfdem.plots.run_figures  # noqa: F401


def _warm_up() -> None:
    """Draw a small figure into memory: loads the fonts and the Agg canvas once."""
    import io

    from pfdem.plots.style import new_figure

    fig, axes = new_figure(width=1.0, height=1.0, margins={})
    axes[0][0].set_title("µ η κ 0.5")
    fig.savefig(io.BytesIO(), format="png", dpi=20)


def main() -> int:
    """Child side: import matplotlib, read the scenario, import its figure module, wait for
    the run, draw it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import_figure_modules()
    from pfdem.plots.drawers import draw_in_two
    from pfdem.plots.run_figures import figure_module

    _warm_up()
    scenario = sys.stdin.buffer.readline().decode().strip()
    if not scenario:  # closed before the run was set up
        return 0
    figure_module(scenario)
    data = sys.stdin.buffer.read()
    if not data:  # the run stopped before its end
        return 0
    run_dir, record, drawers = pickle.loads(data)
    written, drawers = draw_in_two(run_dir, record, drawers)
    sys.stdout.write(json.dumps({"written": [str(p) for p in written], "drawers": drawers}))
    gc.freeze()  # the exit frees by reference count, no collection over matplotlib's objects
    return 0


_early: FigureProcess | None = None


def start_early() -> None:
    """Start a figure process for the run that this command is about to set up, where a
    second core is free (:func:`~pfdem.thread_policy.usable_cores`); the runner takes it
    (:func:`take_early`). Called first thing by ``pfdem run``, so that the child's
    matplotlib import runs beside the run's own imports."""
    global _early
    from pfdem.thread_policy import usable_cores

    if _early is not None or usable_cores() < 2:
        return
    try:
        _early = FigureProcess()
    except OSError:  # no interpreter to start: the runner decides again
        _early = None


def take_early() -> FigureProcess | None:
    """The process :func:`start_early` started, if any (once; the caller closes it)."""
    global _early
    early, _early = _early, None
    return early


if __name__ == "__main__":
    sys.exit(main())
