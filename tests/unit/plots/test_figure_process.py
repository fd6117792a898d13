"""Figures drawn by the child interpreter (``pfdem run``'s way) are those the run draws in
its own process, byte for byte; a child whose run stops exits without drawing, and a child's
failure reaches the parent with its error."""

from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest

import pfdem
import pfdem.driver.runner as runner
import pfdem.plots.run_figures as run_figures
from conftest import PLANAR_FRONT, PLANAR_FRONT_SHORT
from pfdem.plots.figure_process import FigureProcess, FigureProcessError, message, read_message

EXAMPLE, SHORT = PLANAR_FRONT, PLANAR_FRONT_SHORT


def test_the_child_draws_the_same_figures_and_the_parent_never_imports_them(tmp_path, monkeypatch):
    def not_here(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise AssertionError("the parent drew the figures itself")

    monkeypatch.setattr(run_figures, "draw_finished_run", not_here)
    monkeypatch.setattr(runner, "allowed_cores", lambda: 2)
    child = pfdem.run(EXAMPLE, tmp_path / "child", SHORT, figures_in_child=True).out_dir
    monkeypatch.undo()
    here = pfdem.run(EXAMPLE, tmp_path / "here", SHORT).out_dir
    assert json.loads((child / "meta.json").read_text())["figures_drawn_by"] == "child process"
    assert json.loads((here / "meta.json").read_text())["figures_drawn_by"] == "run process"
    drawn = sorted(p.name for p in (child / "figures").iterdir())
    assert drawn and drawn == sorted(p.name for p in (here / "figures").iterdir())
    for name in drawn:
        assert (child / "figures" / name).read_bytes() == (here / "figures" / name).read_bytes()


def test_without_a_free_core_the_run_draws_its_figures_itself(tmp_path, monkeypatch):
    monkeypatch.setattr(runner, "allowed_cores", lambda: 1)
    out = pfdem.run(EXAMPLE, tmp_path / "run", SHORT, figures_in_child=True).out_dir
    assert json.loads((out / "meta.json").read_text())["figures_drawn_by"] == "run process"
    assert sorted((out / "figures").iterdir())


def test_a_message_cut_short_reads_as_the_end_of_the_input():
    stream = io.BytesIO(message("preview", b"abc") + message("draw", b"") + b"draw 10\nxyz")
    assert read_message(stream) == ("preview", b"abc")
    assert read_message(stream) == ("draw", b"")
    assert read_message(stream) is None  # 3 of 10 bytes: the parent stopped writing
    assert read_message(io.BytesIO(b"draw 1")) is None  # the header cut short
    assert read_message(io.BytesIO(b"")) is None


def test_a_closed_child_exits_without_drawing():
    process = FigureProcess("planar_front")
    child = process._child
    process.close()
    assert child is not None and child.returncode == 0
    with pytest.raises(FigureProcessError, match="already been used or closed"):
        process.draw("unused", None)


def test_a_failing_child_raises_with_its_error(tmp_path):
    process = FigureProcess("planar_front")
    missing = tmp_path / "no_such_run"  # no record: the child reads the folder, which is absent
    with pytest.raises(FigureProcessError, match=r"exited with status 1:(.|\n)*no_such_run"):
        process.draw(missing, None)


def test_an_unknown_scenario_fails_in_the_child():
    process = FigureProcess("no_such_scenario")
    with pytest.raises(FigureProcessError, match="no figures registered"):
        process.draw("unused", None)


def test_pfdem_run_never_imports_matplotlib_in_its_own_process(tmp_path):
    script = (
        "import sys\n"
        "import pfdem.driver.runner as runner\n"
        "runner.allowed_cores = lambda: 2  # the child draws, whatever the machine's cores\n"
        "from pfdem.cli import main\n"
        f"code = main(['run', {str(EXAMPLE)!r}, '--out', {str(tmp_path / 'run')!r}, "
        f"'--no-progress', *{['--set=' + s for s in SHORT]!r}])\n"
        "heavy = sorted(m for m in ('matplotlib', 'scipy.fft', 'xarray') if m in sys.modules)\n"
        "print(code, heavy)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    )
    assert done.stdout.strip().splitlines()[-1] == "0 []"
    assert sorted(p.name for p in (tmp_path / "run" / "figures").iterdir())


def test_pfdem_run_starts_its_figure_process_before_numba_and_it_draws_the_same(tmp_path):
    script = (
        "import json, sys\n"
        "import pfdem.thread_policy as policy\n"
        "policy.allowed_cores = lambda: 2  # two cores, whatever the machine's\n"
        "import pfdem.plots.figure_process as fp\n"
        "init, started = fp.FigureProcess.__init__, []\n"
        "def spy(self, scenario=None):\n"
        "    started.append(['numba' in sys.modules, scenario])\n"
        "    init(self, scenario)\n"
        "fp.FigureProcess.__init__ = spy\n"
        "from pfdem.cli import main\n"
        f"code = main(['run', {str(EXAMPLE)!r}, '--out', {str(tmp_path / 'child')!r}, "
        f"'--no-progress', *{['--set=' + s for s in SHORT]!r}])\n"
        "print(json.dumps([code, started]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    )
    assert json.loads(done.stdout.strip().splitlines()[-1]) == [0, [[False, None]]]
    child = tmp_path / "child"
    assert json.loads((child / "meta.json").read_text())["figures_drawn_by"] == "child process"
    here = pfdem.run(EXAMPLE, tmp_path / "here", SHORT).out_dir
    drawn = sorted(p.name for p in (child / "figures").iterdir())
    assert drawn and drawn == sorted(p.name for p in (here / "figures").iterdir())
    for name in drawn:
        assert (child / "figures" / name).read_bytes() == (here / "figures" / name).read_bytes()


def test_an_early_figure_process_is_killed_when_the_run_draws_no_figures(tmp_path, monkeypatch):
    import pfdem.plots.figure_process as figure_process

    monkeypatch.setattr("pfdem.thread_policy.allowed_cores", lambda: 2)
    figure_process.start_early()
    early = figure_process._early
    assert early is not None and early._child is not None
    child = early._child
    pfdem.run(EXAMPLE, tmp_path / "run", [*SHORT, "output.figures=false"], figures_in_child=True)
    assert figure_process.take_early() is None
    assert child.returncode is not None  # ended, not left behind
    assert not sorted((tmp_path / "run" / "figures").iterdir())


def test_a_run_refused_for_bad_input_stops_its_early_figure_process(tmp_path, monkeypatch):
    import pfdem.plots.figure_process as figure_process
    from pfdem.cli import main

    started: list[FigureProcess] = []
    init = FigureProcess.__init__

    def spy(self, scenario=None):  # type: ignore[no-untyped-def]
        init(self, scenario)
        started.append(self)

    monkeypatch.setattr("pfdem.thread_policy.allowed_cores", lambda: 2)
    monkeypatch.setattr(FigureProcess, "__init__", spy)
    bad = ["--set", "run.end_time_s=-1"]
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path / "run"), *bad]) == 2
    assert len(started) == 1 and started[0]._child is None  # closed
    assert figure_process.take_early() is None
