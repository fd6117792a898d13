"""Draw a run's figures in a child interpreter that starts with the run.

``pfdem run`` spends about a second importing matplotlib and loading its fonts before it
can draw, and the drawing itself is pure Python. :class:`FigureProcess` starts a child
interpreter at the beginning of the run (``python -m pfdem.plots.figure_process
SCENARIO``); while the parent builds the scenario and steps, the child imports the
scenario's figure module and draws a small figure into memory (fonts, the Agg canvas), then
waits on its standard input. At the end of the run the parent sends it the run folder and the
:class:`~pfdem.io.run_data.RunRecord` (pickled) and the child draws with the same
:func:`~pfdem.plots.run_figures.draw_finished_run` as the parent would, so the figures are
byte-identical. The parent process never imports matplotlib. :meth:`FigureProcess.start_drawing`
hands the record over from a thread and returns at once (the parent waits for the run's last
files meanwhile); :meth:`FigureProcess.finish_drawing` waits for the figures.

If the run stops before its end, :meth:`FigureProcess.close` closes the child's input: the
child reads an end of file and exits without drawing. The child ignores Ctrl-C (the parent
handles it and closes the child). A failure in the child is raised in the parent as
:class:`FigureProcessError` with the child's error output.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import subprocess
import sys
import threading
from pathlib import Path
from types import TracebackType

from pfdem.io.run_data import RunRecord

CLOSE_TIMEOUT_S = 10.0
"""How long :meth:`FigureProcess.close` waits for the child to exit before killing it."""


class FigureProcessError(RuntimeError):
    """The figure process failed (its error output is in the message)."""


class FigureProcess:
    """A child interpreter, ready to draw the figures of ``scenario`` (see the module)."""

    def __init__(self, scenario: str) -> None:
        self.scenario = scenario
        # the same pfdem as this process's, wherever it was imported from
        source = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(filter(None, [source, env.get("PYTHONPATH")]))
        self._child: subprocess.Popen[bytes] | None = subprocess.Popen(
            [sys.executable, "-m", "pfdem.plots.figure_process", scenario],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            env=env,
        )
        self._drawing: _Exchange | None = None

    def draw(self, run_dir: str | Path, record: RunRecord | None) -> list[Path]:
        """Draw the figures of the run in ``run_dir`` from ``record`` (from the folder when
        None) in the child; returns the files written. The child exits afterwards."""
        self.start_drawing(run_dir, record)
        return self.finish_drawing()

    def start_drawing(self, run_dir: str | Path, record: RunRecord | None) -> None:
        """Hand the run over to the child (from a thread) and return at once; the figures
        are on disk when :meth:`finish_drawing` returns."""
        child = self._child
        if child is None:
            raise FigureProcessError("the figure process has already been used or closed")
        self._child = None
        payload = pickle.dumps((str(run_dir), record), protocol=pickle.HIGHEST_PROTOCOL)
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
                f"the figure process (python -m pfdem.plots.figure_process {self.scenario}) "
                f"exited with status {child.returncode}:\n{tail}"
            )
        if err.strip():
            sys.stderr.write(err.decode(errors="replace"))
        return [Path(p) for p in json.loads(out.decode())]

    def close(self) -> None:
        """Stop the child without drawing (no-op after :meth:`draw`); a drawing started and
        not waited for is stopped (the run failed after handing it over)."""
        exchange, self._drawing = self._drawing, None
        if exchange is not None:
            exchange.stop()
        child, self._child = self._child, None
        if child is None:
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


def _warm_up() -> None:
    """Draw a small figure into memory: loads the fonts and the Agg canvas once."""
    import io

    from pfdem.plots.style import new_figure

    fig, axes = new_figure(width=1.0, height=1.0, margins={})
    axes[0][0].set_title("µ η κ 0.5")
    fig.savefig(io.BytesIO(), format="png", dpi=20)


def main(argv: list[str] | None = None) -> int:
    """Child side: prepare the figure module of ``argv[0]``, wait for the run, draw it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    (scenario,) = sys.argv[1:] if argv is None else argv
    from pfdem.plots.run_figures import draw_finished_run, figure_module

    figure_module(scenario)
    _warm_up()
    data = sys.stdin.buffer.read()
    if not data:  # the run stopped before its end
        return 0
    run_dir, record = pickle.loads(data)
    written = draw_finished_run(run_dir, record)
    sys.stdout.write(json.dumps([str(p) for p in written]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
