"""A campaign killed, interrupted or SIGTERMed: workers end, finished cases are kept."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from pfdem.campaigns.records import read_status

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")

SCRIPT = textwrap.dedent(
    """
    import sys
    from pfdem.campaigns.cli import sigterm_as_interrupt
    from pfdem.campaigns.engine import CampaignInterrupted, run_campaign
    from pfdem.campaigns.executors import ProcessPoolExecutor
    from pfdem.campaigns.spec import campaign_from_mapping
    from pfdem.campaigns.testing import identity_resolve, synthetic_case

    spec = campaign_from_mapping({
        "campaign": {"name": "slow", "quantity": "y",
                     "base": {"synthetic": {"x": 1.0, "sleep_s": 0.0}}},
        "axes": {"synthetic.x": [0.5, 2.0], "synthetic.sleep_s": [120.0]},
    })
    try:
        with sigterm_as_interrupt(), ProcessPoolExecutor(2, threads_per_worker=1) as pool:
            run_campaign(spec, sys.argv[1], pool, case_fn=synthetic_case,
                         resolve=identity_resolve, progress=False, figures=False)
    except CampaignInterrupted as exc:
        print(exc)
        sys.exit(130)
    """
)


def _descendants(pid: int) -> set[int]:
    """Pids of every live descendant of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if fields[0] != "Z":
            parents[int(stat.parent.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier}
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def _interruptible() -> None:
    """Give the campaign Ctrl-C's default disposition: a test runner started in the background
    of a non-interactive shell (``cmd &``) ignores SIGINT, its children inherit that, and a
    Python started with SIGINT ignored keeps ignoring it (as a user's ``pfdem sweep ... &``
    should)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(out: Path) -> tuple[subprocess.Popen[str], set[int]]:
    """Start the slow campaign; return once the slow case runs and the others completed."""
    proc = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=_interruptible,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        records = {p.stem: read_status(p) for p in (out / "status").glob("*.json")}
        states = {name: (r or {}).get("status") for name, r in records.items()}
        if states.get("sleep_s=120") == "running" and list(states.values()).count("completed") == 3:
            workers = _descendants(proc.pid)
            if workers:
                return proc, workers
        assert proc.poll() is None, proc.communicate()[0]
        time.sleep(0.1)
    proc.kill()
    raise AssertionError(f"the campaign did not get going: {proc.communicate()[0]}")


def _wait_gone(pids: set[int], timeout_s: float) -> set[int]:
    deadline = time.monotonic() + timeout_s
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return _alive(pids)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_interrupt_keeps_finished_cases_and_ends_the_workers(
    tmp_path: Path, signum: signal.Signals
) -> None:
    proc, workers = _start(tmp_path)
    os.kill(proc.pid, signum)
    output, _ = proc.communicate(timeout=30)
    assert proc.returncode == 130, output
    assert "3 of 4 case(s) completed and kept" in output
    assert not _wait_gone(workers, 5.0), "worker processes outlived the interrupted campaign"
    status = {p.stem: json.loads(p.read_text())["status"] for p in (tmp_path / "status").iterdir()}
    assert status == {
        "default": "completed",
        "x=0.5": "completed",
        "x=2": "completed",
        "sleep_s=120": "interrupted",
    }
    rows = (tmp_path / "campaign.csv").read_text().splitlines()
    assert len(rows) == 5 and sum(",interrupted," in row for row in rows) == 1


def test_killing_the_parent_ends_its_workers(tmp_path: Path) -> None:
    proc, workers = _start(tmp_path)
    proc.kill()  # SIGKILL: no clean-up code runs in the parent
    proc.wait(timeout=10)
    assert not _wait_gone(workers, 5.0), "worker processes outlived their killed parent"
