"""Fixture and helpers of the slurm tests: they need a running SLURM cluster (.ci/slurm_up.sh).

They are marked ``slurm`` and left out of the default suite; ``.ci/run`` starts the daemons and
runs ``pytest -m slurm``. Where no cluster can be had, every test skips with the reason
(the setup script's, when it failed).
"""

from __future__ import annotations

import importlib.util
import os
import pwd
import shutil
import subprocess
from pathlib import Path

import pytest

STATE = Path(os.environ.get("PFDEM_SLURM_STATE", "/tmp/pfdem-slurm"))


def _unavailable() -> str | None:
    """Why no SLURM cluster can be used here, or None when one answers."""
    if importlib.util.find_spec("dask_jobqueue") is None:
        return 'dask-jobqueue is not installed (pip install -e ".[slurm]")'
    if (STATE / "unavailable").is_file():
        reason = (STATE / "unavailable").read_text(encoding="utf-8").strip()
        return f"the SLURM set-up (.ci/slurm_up.sh) failed: {reason}"
    if "SLURM_CONF" not in os.environ and (STATE / "env").is_file():
        os.environ["SLURM_CONF"] = str(STATE / "slurm.conf")
    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return "no SLURM commands (sinfo, sbatch); start one with .ci/slurm_up.sh as root"
    try:
        done = subprocess.run(
            ["sinfo", "-h", "-o", "%t"], capture_output=True, text=True, timeout=20, check=False
        )
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 20 s"
    if done.returncode != 0 or not done.stdout.strip():
        return f"no SLURM controller answers: {done.stderr.strip() or 'no node'}"
    return None


@pytest.fixture(scope="session")
def slurm() -> None:
    """Skip unless a SLURM cluster answers (SLURM_CONF set from .ci/slurm_up.sh's state)."""
    reason = _unavailable()
    if reason is not None:
        pytest.skip(reason)


def squeue_ids() -> set[str]:
    """Ids of this user's jobs that squeue lists (pending, running or completing)."""
    done = subprocess.run(
        ["squeue", "-h", "-u", pwd.getpwuid(os.getuid()).pw_name, "-o", "%i"],
        capture_output=True,
        text=True,
        check=True,
    )
    return set(done.stdout.split())
