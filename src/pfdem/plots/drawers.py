"""Draw a run's figures in two processes at once: the figure process forks a second drawer.

The figure process (:mod:`pfdem.plots.figure_process`) has imported matplotlib and drawn its
warm-up figure when the run hands it the record; the run's own process only waits for files
then, so where it may run on two cores the figures can be split between two drawers. A figure
module that lists its figures as ``FIGURES`` (:class:`~pfdem.plots.prepared.FigureSpec`, in
the order its ``draw`` writes them; their measured times are used only to balance the two
lists) is drawn by :func:`draw_in_two`: the process ``os.fork()``s (a copy of the warmed-up
interpreter, no second matplotlib import, with the figures prepared from the run's preview,
:mod:`pfdem.plots.prepared`), each side draws or finishes its share, the second drawer sends
back the files it wrote through a pipe and exits. Each figure is drawn by the same function
from the same record by an interpreter in the same state, so the files are byte-identical to
those of one drawer.

Fork safety: the fork happens only on Linux with one thread in the process (checked in
``/proc/self/task``, so threads started by C libraries count too; matplotlib's Agg starts
none). Otherwise, with fewer than two drawers asked for, for a module without ``FIGURES`` or a
run drawn from its folder, one drawer draws everything (:func:`draw_finished_run`, or the
prepared figures' ``finish`` and the others' ``draw`` in ``FIGURES``' order). A
failure of the second drawer (its traceback goes to the shared error output) raises
:class:`SecondDrawerError` in the first, which the figure process reports to the run.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import traceback
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pfdem.io.run_folder import FIGURES_DIR
from pfdem.plots.prepared import DrawOne, FigureSpec, drawing_functions
from pfdem.plots.run_figures import draw_finished_run, figure_module

if TYPE_CHECKING:
    from pfdem.io.run_data import RunRecord


class SecondDrawerError(RuntimeError):
    """The forked second drawer failed (its traceback is in the error output before this)."""


def split_by_time(seconds: Sequence[float]) -> tuple[list[int], list[int]]:
    """Indices of the figures for the first and the second drawer: longest first, each to the
    drawer with less so far (the greedy LPT rule); each list in the original order."""
    shares: tuple[list[int], list[int]] = ([], [])
    totals = [0.0, 0.0]
    for index in sorted(range(len(seconds)), key=lambda i: -seconds[i]):
        side = 0 if totals[0] <= totals[1] else 1
        shares[side].append(index)
        totals[side] += seconds[index]
    return sorted(shares[0]), sorted(shares[1])


def single_threaded() -> bool:
    """Whether this process has one thread, counted by the kernel (Linux only: else False)."""
    if not sys.platform.startswith("linux") or not hasattr(os, "fork"):
        return False
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:
        return False


def draw_in_two(
    run_dir: str | Path,
    record: RunRecord | None,
    drawers: int,
    prepared: Mapping[int, DrawOne] | None = None,
) -> tuple[list[Path], int]:
    """Draw the run's figures as :func:`draw_finished_run` does (same files, same order),
    split between this process and a forked one when ``drawers`` ≥ 2 and it is safe (see the
    module); ``prepared``: the ``finish`` of the figures prepared from the run's preview, by
    index in ``FIGURES`` (:func:`~pfdem.plots.prepared.prepare_figures`). Returns the files
    and the number of drawers that drew them (1 or 2)."""
    if record is None:
        return draw_finished_run(run_dir, record), 1
    figures: Sequence[FigureSpec] | None = getattr(figure_module(record.scenario), "FIGURES", None)
    if figures is None or (drawers < 2 and not prepared):
        return draw_finished_run(run_dir, record), 1
    out = Path(run_dir) / FIGURES_DIR
    out.mkdir(exist_ok=True)
    chosen = drawing_functions(figures, prepared or {})
    if drawers < 2 or len(figures) < 2 or not single_threaded():
        return [draw(record, out) for draw, _ in chosen], 1
    mine, theirs = split_by_time([seconds for _, seconds in chosen])
    written: dict[int, Path] = {}
    sys.stdout.flush()
    sys.stderr.flush()
    reader, writer = os.pipe()
    pid = os.fork()
    if pid == 0:  # the second drawer: never returns
        os.close(reader)
        _second_drawer(writer, [(i, chosen[i][0]) for i in theirs], record, out)
    os.close(writer)
    try:
        for index in mine:
            written[index] = chosen[index][0](record, out)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.close(reader)
        os.waitpid(pid, 0)
        raise
    with os.fdopen(reader, "rb") as pipe:
        report = pipe.read()
    status = os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1])
    result: dict[str, Any] = json.loads(report.decode()) if report else {"error": "no report"}
    if status != 0 or "error" in result:
        names = ", ".join(figures[i].draw.__name__ for i in theirs)
        raise SecondDrawerError(
            f"the second figure drawer (pid {pid}, figures {names}) exited with status "
            f"{status}: {result.get('error')}"
        )
    for index, path in result["written"]:
        written[index] = Path(path)
    return [written[index] for index in range(len(figures))], 2


def _second_drawer(
    writer: int,
    share: list[tuple[int, DrawOne]],
    record: RunRecord,
    out: Path,
) -> None:
    """The forked side: draw ``share``, write ``{"written": [[index, path], ...]}`` (or
    ``{"error": the exception}``, its traceback to the error output) to ``writer`` and exit
    (``os._exit``: no exit handlers of the copied interpreter run twice)."""
    code = 1
    try:
        try:
            result: dict[str, object] = {
                "written": [[index, str(draw(record, out))] for index, draw in share]
            }
            code = 0
        except BaseException as exc:
            traceback.print_exc()
            result = {"error": "".join(traceback.format_exception_only(exc)).strip()}
        data = json.dumps(result).encode()
        while data:
            data = data[os.write(writer, data) :]
    finally:
        try:
            sys.stderr.flush()
        finally:
            os._exit(code)
