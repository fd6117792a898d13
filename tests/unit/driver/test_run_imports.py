"""A run's imports leave out what it does not use: tqdm where no bar is shown, the analysis
fits (Spiers law, theory, regression) that only campaigns need."""

from __future__ import annotations

import subprocess
import sys


def test_a_run_without_a_progress_bar_does_not_import_tqdm_or_the_fits(tmp_path):
    code = (
        "import sys, pfdem\n"
        "pfdem.run('examples/indentation.toml', sys.argv[1], "
        "['output.figures=false', 'run.end_time_s=20000.0'], progress=False)\n"
        "print(sorted(m for m in ('tqdm', 'pfdem.analysis.fits', 'pfdem.analysis.spiers_law') "
        "if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "run")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_the_fits_are_still_there_by_their_package():
    from pfdem.analysis import FIT_MODELS, fit_spiers
    from pfdem.analysis.fits import fit_spiers as direct

    assert fit_spiers is direct and FIT_MODELS
