"""The verification cases by name, and the runner behind ``pfdem verify``.

Each case is a pure function ``case(quick: bool) -> dict`` with at least ``error``,
``threshold`` and ``passed``; convergence cases add ``order``, ``order_threshold`` and the
per-resolution errors. Thresholds are constants of the case modules (from issue 2), never
adapted to a result.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

from pfdem.verification.convergence import CaseResult
from pfdem.verification.diffusion_modes import (
    case_diffusion_axisymmetric,
    case_diffusion_cartesian,
)
from pfdem.verification.flat_exchange import case_flat_dissolution, case_flat_precipitation
from pfdem.verification.front_velocity import case_front_velocity
from pfdem.verification.mass_conservation import case_mass_conservation
from pfdem.verification.pfhub_bm7 import case_pfhub_bm7
from pfdem.verification.tanh_profile import case_tanh_profile
from pfdem.verification.tilt_sign import case_tilt_sign

log = logging.getLogger(__name__)

CaseFunction = Callable[[bool], CaseResult]

CASES: dict[str, CaseFunction] = {
    "tanh_profile": case_tanh_profile,
    "front_velocity": case_front_velocity,
    "pfhub_bm7": case_pfhub_bm7,
    "diffusion_cartesian": case_diffusion_cartesian,
    "diffusion_axisymmetric": case_diffusion_axisymmetric,
    "mass_conservation": case_mass_conservation,
    "tilt_sign": case_tilt_sign,
    "flat_precipitation": case_flat_precipitation,
    "flat_dissolution": case_flat_dissolution,
}
"""Every registered case, in the order ``pfdem verify`` runs them."""


def case_names() -> list[str]:
    """Names of the registered cases, in run order."""
    return list(CASES)


def run_verification(names: Sequence[str] | None = None, quick: bool = False) -> dict[str, Any]:
    """Run the named cases (all when ``names`` is None) and collect their records.

    Parameters
    ----------
    names : case names (see :func:`case_names`); unknown names raise ``ValueError``
    quick : the coarser, faster resolutions the test suite uses

    Returns
    -------
    ``{"cases": {name: record}}``; each record also gets ``runtime_s`` and ``quick``.
    """
    selected = case_names() if names is None else list(dict.fromkeys(names))
    unknown = [name for name in selected if name not in CASES]
    if unknown:
        raise ValueError(
            f"unknown verification case(s) {', '.join(unknown)}; valid: {', '.join(CASES)}"
        )
    results: dict[str, CaseResult] = {}
    for name in selected:
        start = time.perf_counter()
        record = CASES[name](quick)
        record["runtime_s"] = time.perf_counter() - start
        record["quick"] = quick
        log.info(
            "%s: error %.3g (threshold %.3g) %s in %.1f s",
            name,
            record["error"],
            record["threshold"],
            "passed" if record["passed"] else "FAILED",
            record["runtime_s"],
        )
        results[name] = record
    return {"cases": results}
