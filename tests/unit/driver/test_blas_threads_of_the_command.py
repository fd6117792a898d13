"""The ``pfdem`` command's process starts NumPy's and SciPy's OpenBLAS with one thread (no
spinning pool at import), unless the user set ``OPENBLAS_NUM_THREADS``; ``pfdem.cli.main``
called from Python leaves the caller's environment alone."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

# The command's process with its main replaced: report the variable and the pools' sizes.
SCRIPT = """
import json, sys
import pfdem.cli as cli

def report(argv=None):
    import os
    import numpy, scipy.sparse.linalg  # both OpenBLAS copies loaded
    from pfdem.blas_threads import blas_thread_counts
    print(json.dumps([os.environ.get("OPENBLAS_NUM_THREADS"), blas_thread_counts()]))
    return 0

cli.main = report
sys.exit(cli.console_main())
"""


def _command_report(env_value: str | None) -> tuple[str | None, list[int]]:
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if env_value is not None:
        env["OPENBLAS_NUM_THREADS"] = env_value
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, check=True
    )
    value, counts = json.loads(out.stdout.strip().splitlines()[-1])
    return value, counts


def test_the_command_starts_openblas_with_one_thread():
    value, counts = _command_report(None)
    if not counts:
        pytest.skip("no OpenBLAS found in this process (not Linux, or another BLAS)")
    assert value == "1"
    assert counts == [1] * len(counts)


def test_a_users_setting_wins():
    value, counts = _command_report("2")
    if not counts:
        pytest.skip("no OpenBLAS found in this process (not Linux, or another BLAS)")
    assert value == "2"
    assert max(counts) == 2 or os.cpu_count() == 1


def test_main_from_python_leaves_the_environment_alone(monkeypatch):
    from pfdem.cli import main

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    assert "OPENBLAS_NUM_THREADS" not in os.environ
