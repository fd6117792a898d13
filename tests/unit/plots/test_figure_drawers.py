"""Two figure drawers (the figure process forked after its warm-up) write the files one drawer
writes, byte for byte; a failure of the second drawer reaches the run; one drawer draws all
where one core is usable or another thread is alive."""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pfdem
import pfdem.plots.figure_process as figure_process
import pfdem.thread_policy as thread_policy
from conftest import INDENTATION, INDENTATION_SHORT
from pfdem.io.run_data import preview_record, read_run_record
from pfdem.io.run_folder import RunFolder
from pfdem.plots.drawers import split_by_time
from pfdem.plots.figure_process import CHILD_ENVIRONMENT, FigureProcess, FigureProcessError

EXAMPLE = INDENTATION
SHORT = INDENTATION_SHORT
NAMES = ["displacement.png", "saturation.png", "fields.png"]
LINUX_ONLY = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forks on Linux only")

# the figure process's state before drawing (imports, warm-up), then draw_in_two with os.fork
# counted; argv: run folder, output folder, drawers, "thread" to keep a second thread alive
DRAWER = r"""
import json, os, sys, threading
from pathlib import Path
from pfdem.plots.figure_process import _warm_up, import_figure_modules
import_figure_modules()
_warm_up()
from pfdem.io.run_data import preview_record, read_run_record
from pfdem.io.run_folder import RunFolder
from pfdem.plots.drawers import draw_in_two
record = read_run_record(RunFolder(Path(sys.argv[1])), None)
forks, fork = [], os.fork
def counted():
    forks.append(1)
    return fork()
os.fork = counted
stop = threading.Event()
if sys.argv[4] == "thread":
    threading.Thread(target=stop.wait).start()
written, drawers = draw_in_two(sys.argv[2], record, int(sys.argv[3]))
stop.set()
assert drawers == 1 + len(forks), (drawers, forks)
print(json.dumps([len(forks), [p.name for p in written]]))
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short indentation run, its figures drawn by the run's process (one drawer)."""
    out = tmp_path_factory.mktemp("drawers") / "run"
    return pfdem.run(EXAMPLE, out, SHORT).out_dir


def _draw(run_dir: Path, out: Path, drawers: int, thread: bool = False) -> tuple[int, list[str]]:
    out.mkdir()
    done = subprocess.run(
        [
            sys.executable,
            "-c",
            DRAWER,
            str(run_dir),
            str(out),
            str(drawers),
            str(thread and "thread"),
        ],
        capture_output=True,
        text=True,
        env={**os.environ, **CHILD_ENVIRONMENT},  # as the figure process has it
    )
    assert done.returncode == 0, done.stderr
    forks, names = json.loads(done.stdout.strip().splitlines()[-1])
    return int(forks), list(names)


def _assert_same_files(a: Path, b: Path) -> None:
    for name in NAMES:
        assert (a / "figures" / name).read_bytes() == (b / "figures" / name).read_bytes(), name


def test_the_split_balances_the_longest_figure_against_the_rest() -> None:
    assert split_by_time([0.10, 0.11, 0.53]) == ([2], [0, 1])
    assert split_by_time([1.0, 1.0, 1.0, 1.0]) == ([0, 2], [1, 3])
    assert split_by_time([0.5]) == ([0], [])


@LINUX_ONLY
def test_two_drawers_write_the_bytes_of_one(run_dir: Path, tmp_path: Path) -> None:
    forks, written = _draw(run_dir, tmp_path / "two", 2)
    assert forks == 1 and written == NAMES
    _assert_same_files(run_dir, tmp_path / "two")


def test_with_a_second_thread_alive_one_drawer_draws_all(run_dir: Path, tmp_path: Path) -> None:
    forks, written = _draw(run_dir, tmp_path / "thread", 2, thread=True)
    assert forks == 0 and written == NAMES
    _assert_same_files(run_dir, tmp_path / "thread")


def test_asked_for_one_drawer_it_does_not_fork(run_dir: Path, tmp_path: Path) -> None:
    forks, written = _draw(run_dir, tmp_path / "one", 1)
    assert forks == 0 and written == NAMES
    _assert_same_files(run_dir, tmp_path / "one")


@LINUX_ONLY
def test_the_figure_process_draws_in_two_the_files_of_one(run_dir: Path, tmp_path: Path) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    process = FigureProcess("indentation")
    written = process.draw(tmp_path, record, drawers=2)
    assert [p.name for p in written] == NAMES and process.drawers == 2
    assert all(p.parent == tmp_path / "figures" for p in written)
    _assert_same_files(run_dir, tmp_path)


def _wait_until_idle(process: FigureProcess, quiet_s: float = 0.5) -> None:
    """Until the child has read its preview and used no CPU for ``quiet_s`` (it waits for the
    record: its figures are prepared); from /proc (Linux)."""
    assert process._preview is not None and process._child is not None
    process._preview.join()
    stat, last, since = Path(f"/proc/{process._child.pid}/stat"), -1, time.monotonic()
    deadline = since + 60.0
    while time.monotonic() < deadline:
        fields = stat.read_text().rsplit(")", 1)[1].split()
        cpu = int(fields[11]) + int(fields[12])
        if cpu != last:
            last, since = cpu, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.05)
    raise AssertionError("the figure process did not settle")


@LINUX_ONLY
def test_from_a_preview_the_figure_process_finishes_the_files_of_one(
    run_dir: Path, tmp_path: Path
) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    process = FigureProcess("indentation")
    process.preview(preview_record("indentation", record.first_snapshot))
    with pytest.raises(FigureProcessError, match="has a preview already"):
        process.preview(preview_record("indentation", record.first_snapshot))
    _wait_until_idle(process)  # else the record may come first: figures drawn afresh
    written = process.draw(tmp_path, record, drawers=2)
    assert [p.name for p in written] == NAMES
    assert process.prepared == len(NAMES) and process.drawers == 2
    _assert_same_files(run_dir, tmp_path)


def test_a_record_coming_with_the_preview_is_drawn_afresh(run_dir: Path, tmp_path: Path) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    process = FigureProcess("indentation")
    process.preview(preview_record("indentation", record.first_snapshot))
    written = process.draw(tmp_path, record, drawers=1)  # at once, behind the preview
    assert [p.name for p in written] == NAMES and process.prepared < len(NAMES)
    _assert_same_files(run_dir, tmp_path)


def test_a_child_sent_a_preview_is_stopped_without_drawing(run_dir: Path) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    process = FigureProcess("indentation")
    child = process._child
    process.preview(preview_record("indentation", record.first_snapshot))
    process.close()  # the run stopped: the child may still be building the figures
    assert child is not None and child.returncode is not None
    with pytest.raises(FigureProcessError, match="already been used or closed"):
        process.draw(run_dir, record)


def test_a_child_failing_after_its_preview_raises_with_its_error(
    run_dir: Path, tmp_path: Path
) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    process = FigureProcess("indentation")
    process.preview(preview_record("indentation", record.first_snapshot))
    missing = tmp_path / "no_such_run"  # no record: the child reads the folder, which is absent
    with pytest.raises(FigureProcessError, match=r"exited with status 1:(.|\n)*no_such_run"):
        process.draw(missing, None)


@LINUX_ONLY
def test_a_failing_figure_of_the_second_drawer_reaches_the_run(run_dir: Path, tmp_path) -> None:
    record = read_run_record(RunFolder(run_dir), None)
    # displacement and saturation (the second drawer's share) need the series' time_s; the
    # fields map (the first drawer's) does not
    series = {name: values for name, values in record.series.items() if name != "time_s"}
    broken = dataclasses.replace(record, series=series)
    with pytest.raises(
        FigureProcessError,
        match=r"second figure drawer .*_displacement, _saturation.*KeyError: 'time_s'",
    ):
        FigureProcess("indentation").draw(tmp_path, broken, drawers=2)
    assert (tmp_path / "figures" / "fields.png").exists()  # the first drawer's share is done


@pytest.mark.parametrize("cores", [1, 2])
def test_the_parent_asks_for_two_drawers_only_with_two_allowed_cores(
    cores: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    payloads: list[bytes] = []

    class Kept:
        def __init__(
            self, child: subprocess.Popen[bytes], payload: bytes, after: object = None
        ) -> None:
            assert after is None  # no preview was sent
            payloads.append(payload)
            child.kill()
            child.wait()

    monkeypatch.setattr(thread_policy, "allowed_cores", lambda: cores)
    monkeypatch.setattr(figure_process, "_Exchange", Kept)
    FigureProcess("indentation").start_drawing(tmp_path, None)
    header, payload = payloads[0].split(b"\n", 1)
    assert header == f"draw {len(payload)}".encode()
    run, record, drawers = pickle.loads(payload)
    assert (run, record, drawers) == (str(tmp_path), None, cores)
