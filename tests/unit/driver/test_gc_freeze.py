"""The cyclic garbage collector skips the objects that exist before the first step, during
the run only when called through the API or ``pfdem.cli.main`` (nothing stays frozen: no
leak in a campaign worker or a test session), and for good in the ``pfdem run`` command (its
imports, and everything at its exit)."""

from __future__ import annotations

import gc
import json
import subprocess
import sys

import pytest

import pfdem
from conftest import PLANAR_FRONT, PLANAR_FRONT_SHORT
from pfdem.driver.simulation import Simulation

EXAMPLE, SHORT = PLANAR_FRONT, PLANAR_FRONT_SHORT


def test_main_called_from_python_leaves_nothing_frozen(tmp_path):
    if gc.get_freeze_count():
        pytest.skip("objects already frozen in this test process")
    from pfdem.cli import main

    assert (
        main(
            [
                "run",
                str(EXAMPLE),
                "--out",
                str(tmp_path / "run"),
                "--no-progress",
                *[f"--set={s}" for s in SHORT],
            ]
        )
        == 0
    )
    assert gc.get_freeze_count() == 0 and gc.isenabled()


def test_an_api_run_freezes_during_the_run_only(tmp_path, monkeypatch):
    if gc.get_freeze_count():
        pytest.skip("objects already frozen in this test process")
    during: list[int] = []
    step = Simulation._step_to_end

    def watched(self, fresh):  # type: ignore[no-untyped-def]
        during.append(gc.get_freeze_count())
        return step(self, fresh)

    monkeypatch.setattr(Simulation, "_step_to_end", watched)
    pfdem.run(EXAMPLE, tmp_path / "run", SHORT)
    assert during and during[0] > 1000  # the modules, config and scenario
    assert gc.get_freeze_count() == 0 and gc.isenabled()


def test_pfdem_run_freezes_its_imports_and_everything_at_its_exit(tmp_path):
    script = (
        "import gc, json, sys\n"
        "from pfdem.driver.simulation import Simulation\n"
        "step, seen = Simulation._step_to_end, []\n"
        "def watched(self, fresh):\n"
        "    seen.append([gc.get_freeze_count(), gc.isenabled()])\n"
        "    return step(self, fresh)\n"
        "Simulation._step_to_end = watched\n"
        "from pfdem.cli import console_main\n"
        f"sys.argv = ['pfdem', 'run', {str(EXAMPLE)!r}, '--out', {str(tmp_path / 'run')!r}, "
        f"'--no-progress', *{['--set=' + s for s in SHORT]!r}]\n"
        "code = console_main()\n"
        "print(json.dumps([code, seen, gc.isenabled(), len(gc.get_objects())]))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    )
    code, seen, enabled, tracked = json.loads(done.stdout.strip().splitlines()[-1])
    assert code == 0 and enabled
    assert seen[0][0] > 10_000 and seen[0][1]  # numba's and scipy's objects, gc on
    assert tracked < 1000  # all but the last few frozen: the exit collects nothing big
