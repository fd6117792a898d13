"""Draw a run's figures in a child interpreter that starts with the run.

``pfdem run`` spends about a second importing matplotlib and loading its fonts before it can
draw, and the drawing itself is pure Python. :class:`FigureProcess` starts a child
interpreter (``python -m pfdem.plots.figure_process``) at the beginning of the command,
before the run's own numba and scipy imports (:func:`start_early`, called by ``pfdem run``;
the runner takes it with :func:`take_early`, or starts one itself); while the parent
imports, builds the scenario and steps, the child imports matplotlib, draws a small figure
into memory (fonts, the Agg canvas) if nothing is waiting for it yet, then reads the
scenario's name from its standard input (:meth:`FigureProcess.prepare`, once the parent has
read the config), imports that scenario's figure module and, while the parent builds the
scenario, builds the figures that need nothing of the run (``frame_only``). When a fresh run
starts stepping the parent sends a preview, its initial state
(:meth:`FigureProcess.preview`): the child builds the figures that can be built from it and
draws them into memory (:mod:`pfdem.plots.prepared`) while the run steps. At the end of the
run the parent sends it the run folder and the
:class:`~pfdem.io.run_data.RunRecord` (pickled) and the child finishes the prepared figures
and draws the others with the same functions as
:func:`~pfdem.plots.run_figures.draw_finished_run`, so the figures are byte-identical to
the parent's. Where the parent may run on two cores
(:func:`~pfdem.thread_policy.allowed_cores`; it only waits for files at the hand-over) the
child forks a second drawer and the two split the figures (:mod:`pfdem.plots.drawers`), else
it draws them alone. The parent process never imports matplotlib.
:meth:`FigureProcess.start_drawing` hands the record over from a thread and returns at once
(the parent waits for the run's last files meanwhile); :meth:`FigureProcess.finish_drawing`
waits for the figures.

The child's input after the scenario's line is a sequence of messages, each a line ``KIND
SIZE`` and SIZE bytes of pickle: at most one ``preview`` (a record), then one ``draw`` (run
folder, record, drawers). If the run stops before its end, :meth:`FigureProcess.close`
closes the child's input: the child reads an end of file and exits without drawing; a child
that was never told its scenario, or that was sent a preview (it may be building figures in
memory), is killed: it has nothing to finish and has written nothing. The child ignores
Ctrl-C (the parent handles it and closes the child). A failure in the child is raised in the
parent as :class:`FigureProcessError` with the child's error output.
"""

from __future__ import annotations

import gc
import json
import os
import pickle
import select
import signal
import subprocess
import sys
import threading
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:  # not imported: pfdem run starts this process before numpy is imported
    from pfdem.io.run_data import RunRecord

CHILD_ENVIRONMENT = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
"""Set for the child: numpy's BLAS then starts no thread pool at import (the figures need
none), so the child has one thread and may fork a second drawer (:mod:`pfdem.plots.drawers`)."""

CLOSE_TIMEOUT_S = 10.0
"""How long :meth:`FigureProcess.close` waits for the child to exit before killing it."""

PREVIEW, DRAW = "preview", "draw"
"""The kinds of message on the child's input (see the module)."""


def message(kind: str, payload: bytes) -> bytes:
    """One message of the child's input: the line ``KIND SIZE``, then the payload."""
    return f"{kind} {len(payload)}\n".encode() + payload


def read_message(stream: IO[bytes]) -> tuple[str, bytes] | None:
    """The next message of ``stream`` as (kind, payload); None at its end (also in the middle
    of a message: the parent stopped). ``stream`` unbuffered (the child's standard input,
    opened with ``buffering=0``) so that :func:`input_waiting` sees what has not been read."""
    header = stream.readline()
    if not header.endswith(b"\n"):
        return None
    kind, size = header.decode().split()
    chunks, left = [], int(size)
    while left > 0:
        chunk = stream.read(left)
        if not chunk:
            return None
        chunks.append(chunk)
        left -= len(chunk)
    return kind, b"".join(chunks)


def input_waiting(stream: IO[bytes]) -> bool:
    """Whether the unbuffered ``stream`` has something to read now (a message, or its end)."""
    return bool(select.select([stream], [], [], 0)[0])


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
        self._preview: _Writer | None = None
        self._drawing: _Exchange | None = None
        self.drawers = 0
        """How many processes drew the figures (1 or 2), once :meth:`finish_drawing` returned."""
        self.prepared = 0
        """How many figures were finished from their preparation (the others were drawn
        afresh), once :meth:`finish_drawing` returned."""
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

    def preview(self, record: RunRecord) -> None:
        """Send the child a preview of the run (its initial state,
        :func:`~pfdem.io.run_data.preview_record`) to prepare the figures from while the run
        steps (:mod:`pfdem.plots.prepared`). From a thread: returns at once (the child may
        still be importing). Once, after :meth:`prepare` and before :meth:`start_drawing`."""
        child = self._child
        if child is None or child.stdin is None or self.scenario is None:
            raise FigureProcessError("the figure process cannot take a preview now")
        if self._preview is not None:
            raise FigureProcessError("the figure process has a preview already")
        payload = pickle.dumps(record, protocol=pickle.HIGHEST_PROTOCOL)
        self._preview = _Writer(child.stdin, message(PREVIEW, payload))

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
        between two processes, 1 for one; None: 2 where this process may run on two cores
        (:func:`~pfdem.thread_policy.allowed_cores`)."""
        child = self._child
        if child is None:
            raise FigureProcessError("the figure process has already been used or closed")
        self._child = None
        if drawers is None:
            from pfdem.thread_policy import allowed_cores

            drawers = 2 if allowed_cores() >= 2 else 1
        payload = pickle.dumps((str(run_dir), record, drawers), protocol=pickle.HIGHEST_PROTOCOL)
        preview, self._preview = self._preview, None
        self._drawing = _Exchange(child, message(DRAW, payload), after=preview)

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
        self.prepared = int(result["prepared"])
        return [Path(p) for p in result["written"]]

    def close(self) -> None:
        """Stop the child without drawing (no-op after :meth:`draw`); a drawing started and
        not waited for is stopped (the run failed after handing it over)."""
        exchange, self._drawing = self._drawing, None
        if exchange is not None:
            exchange.stop()
        child, self._child = self._child, None
        preview, self._preview = self._preview, None
        if child is None:
            return
        if self.scenario is None or preview is not None:  # nothing to finish: no need to wait
            child.kill()
            if preview is not None:
                preview.join()  # its write fails once the child is gone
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


class _Writer:
    """``stream.write(data)`` in a thread (the reader may not read yet); a closed reader ends
    it quietly (the child died: the drawing reports its error output)."""

    def __init__(self, stream: IO[bytes], data: bytes) -> None:
        self._stream = stream
        self._data = data
        self._thread = threading.Thread(target=self._write, name="pfdem-preview", daemon=True)
        self._thread.start()

    def _write(self) -> None:
        try:
            self._stream.write(self._data)
            self._stream.flush()
        except (OSError, ValueError):
            pass

    def join(self) -> None:
        self._thread.join()


class _Exchange:
    """``child.communicate(payload)`` in a thread, once the write ``after`` (a preview) is
    done: the payload written, the output read."""

    def __init__(
        self, child: subprocess.Popen[bytes], payload: bytes, after: _Writer | None = None
    ) -> None:
        self.child = child
        self._payload = payload
        self._after = after
        self._output: tuple[bytes, bytes] | None = None
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._talk, name="pfdem-figures", daemon=True)
        self._thread.start()

    def _talk(self) -> None:
        try:
            if self._after is not None:
                self._after.join()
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
    """Draw a small figure into memory: loads the fonts and the Agg canvas once (35 ms of
    CPU that the first figure drawn afterwards no longer spends)."""
    import io

    from pfdem.plots.style import new_figure

    fig, axes = new_figure(width=1.0, height=1.0, margins={})
    axes[0][0].set_title("µ η κ 0.5")
    fig.savefig(io.BytesIO(), format="png", dpi=20)


def main() -> int:
    """Child side: import matplotlib, read the scenario, import its figure module, prepare
    the figures from the preview if one comes, wait for the run, draw it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import_figure_modules()
    from pfdem.plots.drawers import draw_in_two
    from pfdem.plots.prepared import DrawOne, prepare_figures
    from pfdem.plots.run_figures import figure_module

    # unbuffered: nothing is read ahead that input_waiting would miss
    stdin = open(sys.stdin.fileno(), "rb", buffering=0, closefd=False)  # noqa: SIM115

    def waiting() -> bool:
        return input_waiting(stdin)

    # The warm-up only fills time the child would wait anyway: with the scenario or a
    # message already waiting, the first figure it builds loads the fonts instead.
    warmed = not waiting()
    if warmed:
        _warm_up()
    scenario = stdin.readline().decode().strip()
    if not scenario:  # closed before the run was set up
        return 0
    module = figure_module(scenario)
    figures = getattr(module, "FIGURES", ())
    # while the run builds its scenario: the figures that need no preview
    prepared: dict[int, DrawOne] = prepare_figures(figures, None, waiting)
    if not (warmed or prepared or waiting()):
        _warm_up()
    while True:
        received = read_message(stdin)
        if received is None:  # the run stopped before its end
            return 0
        kind, data = received
        if kind == PREVIEW:
            prepared |= prepare_figures(figures, pickle.loads(data), waiting, prepared)
            gc.freeze()  # the figures live to the end: no collection goes over them again
            continue
        if kind != DRAW:
            raise FigureProcessError(f"unknown message {kind!r} on the figure process's input")
        run_dir, record, drawers = pickle.loads(data)
        written, drawers = draw_in_two(run_dir, record, drawers, prepared)
        used = len(prepared) if record is not None else 0
        result = {"written": [str(p) for p in written], "drawers": drawers, "prepared": used}
        sys.stdout.write(json.dumps(result))
        return 0


_early: FigureProcess | None = None


def start_early() -> None:
    """Start a figure process for the run that this command is about to set up, where this
    process may run on two cores (:func:`~pfdem.thread_policy.allowed_cores`); the runner takes it
    (:func:`take_early`). Called first thing by ``pfdem run``, so that the child's
    matplotlib import runs beside the run's own imports."""
    global _early
    from pfdem.thread_policy import allowed_cores

    if _early is not None or allowed_cores() < 2:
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


def exit_now(code: int) -> None:
    """Flush the output and end the process without the interpreter's teardown: freeing
    matplotlib's objects one by one took ~25 ms that the run waited for (its files are
    closed, nothing else is left to do)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    exit_now(main())  # an exception in main() exits the usual way, with its traceback
