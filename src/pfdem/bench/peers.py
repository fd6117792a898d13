"""``pfdem bench --peers``: pfdem timed side by side with FiPy and py-pde (extra ``pfdem[peers]``).

Three comparisons, each reported as ratios ``t_peer / t_pfdem`` (above 1: pfdem faster):

1. ``peer_bm7`` — PFHub BM7a (:mod:`pfdem.verification.pfhub_bm7`) to t = 8 at three
   resolutions, the L2 error of every code stated beside its time (same grid and step:
   the time to reach the same error). Against py-pde also pfdem's semi-implicit SBDF2
   scheme at its accuracy-based step (one cell of interface advance per step, one
   Helmholtz solve per step) on three finer grids (``imex_rows``): time to solution at
   equal L2 error ("equal" as in :mod:`pfdem.bench.imex`: pfdem's error within 5 % of
   py-pde's), with the goal of issue 11, ``t_py-pde / t_pfdem`` ≥ :data:`IMEX_GOAL`,
   stated per resolution.
2. ``peer_stiff_diffusion`` — 100 implicit steps (Δt = 1) on the stiff packing map
   (:func:`pfdem.bench.diffusion_solve.packing_map`: κ_c = 0 in grains, 1 in the film, 100 in
   the pore) at 256², 512², 1024²; the max difference of the solutions is stated first.
   pfdem's step is stated against its memory floor (the factor read once per step at the
   same-size copy rate). FiPy at 1024² and py-pde at 512² and 1024² take minutes per run:
   they run only with ``--large`` (one alternated pair each); ``pfdem bench --only
   peer_stiff_diffusion [--large]`` runs this comparison alone.
3. ``peer_coupled`` — the coupled Allen-Cahn + solute equations of the indentation test on
   its default grid (plane geometry, maps frozen: see :mod:`pfdem.bench.peer_models`),
   the front rate of every code stated against pfdem's.

Repeat rule: the two codes run alternately (pfdem, peer, peer, pfdem, ...), each pair gives
one ratio; after ``MIN_PAIRS`` pairs the comparison stops when the last three ratios lie
within ``SPREAD_TARGET`` of their median ((max - min)/median), else at ``MAX_PAIRS`` or once
``TIME_BUDGET_S`` has been spent; the median ratio and that spread are reported, with
``stable`` telling which rule stopped it. A peer that is not installed is ``skipped``.

Each comparison also gives pfdem's step against its floor, measured in the same run and
without any peer (``pfdem_floor``: :mod:`pfdem.bench.floors` for BM7's explicit run and the
coupled problem, :func:`stiff_floor` for the stiff diffusion).
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pfdem.bench.floors import bm7_floor, coupled_floor

PEERS = {"fipy": "fipy", "py-pde": "pde"}
"""Peer name → the module it is imported as."""

MIN_PAIRS = 3
MAX_PAIRS = 6
SPREAD_TARGET = 0.15
TIME_BUDGET_S = 45.0
"""Per comparison: no new pair starts once this much time has been spent (after 2 pairs)."""

IMEX_GOAL = 3.0
"""Issue 11: pfdem's semi-implicit BM7 scheme (SBDF2) at least 3× faster than py-pde's
explicit scheme at equal L2 error."""


def import_peer(name: str) -> Any | None:
    """The peer's module, or None when it is not installed."""
    try:
        return importlib.import_module(PEERS[name])
    except ImportError:
        return None


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def alternate_ratio(
    ours: Callable[[], Any],
    peer: Callable[[], Any],
    min_pairs: int = MIN_PAIRS,
    max_pairs: int = MAX_PAIRS,
    budget_s: float = TIME_BUDGET_S,
) -> dict[str, Any]:
    """Time ``ours`` and ``peer`` alternately until the ratio ``t_peer/t_ours`` is stable.

    Pairs alternate their order (AB, BA, ...) so a drift of the machine's load cancels.
    Returns the median ratio, the spread of the last three ((max - min)/median), the pairs,
    both best times [s] and whether the spread rule (not the count or budget) stopped it.
    """
    ratios: list[float] = []
    t_ours: list[float] = []
    t_peer: list[float] = []
    start = time.perf_counter()
    stable = False
    for k in range(max_pairs):
        if k % 2 == 0:
            a, _ = _timed(ours)
            b, _ = _timed(peer)
        else:
            b, _ = _timed(peer)
            a, _ = _timed(ours)
        t_ours.append(a)
        t_peer.append(b)
        ratios.append(b / a)
        last = ratios[-3:]
        spread = (max(last) - min(last)) / float(np.median(last))
        if len(ratios) >= min_pairs and spread <= SPREAD_TARGET:
            stable = True
            break
        if len(ratios) >= 2 and time.perf_counter() - start > budget_s:
            break
    last = ratios[-3:]
    return {
        "ratio": float(np.median(ratios)),
        "spread": (max(last) - min(last)) / float(np.median(last)),
        "pairs": len(ratios),
        "ratios": ratios,
        "stable": stable,
        "pfdem_best_s": min(t_ours),
        "peer_best_s": min(t_peer),
    }


def _skipped(name: str) -> dict[str, Any]:
    return {"skipped": f"{name} is not installed (pip install 'pfdem[peers]')"}


def bm7_comparison(quick: bool = False) -> dict[str, Any]:
    """PFHub BM7a at three resolutions: L2 errors and ``t_peer/t_pfdem`` per peer; against
    py-pde also pfdem's SBDF2 at three finer ones (:func:`bm7_imex_rows`)."""
    from pfdem.bench import peer_models as pm
    from pfdem.verification.pfhub_bm7 import l2_error

    resolutions = [16, 24, 32] if quick else [64, 96, 128]
    end_time = 0.5 if quick else 8.0
    out: dict[str, Any] = {"resolutions": resolutions, "end_time": end_time}
    out["pfdem_floor"] = {str(nx): bm7_floor(nx, end_time) for nx in resolutions}
    for name, runner in (("py-pde", pm.bm7_pypde), ("fipy", pm.bm7_fipy)):
        module = import_peer(name)
        if module is None:
            out[name] = _skipped(name)
            continue
        rows = []
        for nx in resolutions:
            ours_error = l2_error(nx, end_time)
            peer_run = runner(module, nx, end_time)  # compiles / builds the equation once
            peer_error = peer_run()
            timing = alternate_ratio(functools.partial(l2_error, nx, end_time), peer_run)
            rows.append({"nx": nx, "pfdem_l2": ours_error, "peer_l2": peer_error, **timing})
        out[name] = {"rows": rows}
        if name == "py-pde":
            out[name]["imex_rows"] = bm7_imex_rows(module, quick)
    return out


MAX_SAMPLE_S = 0.5
"""Longest pfdem sample in :func:`bm7_imex_rows` [s] (back-to-back runs of its solve)."""


def _repeated(fn: Callable[[], Any], runs: int) -> None:
    for _ in range(runs):
        fn()


def _per_run(timing: dict[str, Any], runs: int) -> dict[str, Any]:
    """The timing of :func:`alternate_ratio` with pfdem's samples of ``runs`` runs each,
    per run (the spread, a relative measure, is unchanged)."""
    return {
        **timing,
        "ratio": timing["ratio"] * runs,
        "ratios": [ratio * runs for ratio in timing["ratios"]],
        "pfdem_best_s": timing["pfdem_best_s"] / runs,
    }


def bm7_imex_rows(
    pde: Any, quick: bool = False, resolutions: list[int] | None = None
) -> list[dict[str, Any]]:
    """pfdem SBDF2 (its step rule) against py-pde's explicit Euler on BM7 to t = 8.

    Each row states both L2 errors, their ratio and whether they are equal (IMEX error ≤
    (1 + :data:`pfdem.bench.imex.EQUAL_ERROR_TOLERANCE`) × py-pde's), the step counts, the
    timing of :func:`alternate_ratio` and ``goal_met``: equal errors and ratio ≥ IMEX_GOAL.
    A pfdem sample is ``pfdem_runs_per_sample`` back-to-back runs (as long as one py-pde
    run, at most :data:`MAX_SAMPLE_S`), a py-pde sample one run; times and ratios are per run.
    ``quick``: nx = 48, 64, 96 to t = 0.5 (else 128, 256, 384 to t = 8); ``resolutions``
    overrides the grids.
    """
    from pfdem.bench import peer_models as pm
    from pfdem.bench.imex import EQUAL_ERROR_TOLERANCE
    from pfdem.verification.pfhub_bm7 import l2_error_sbdf2

    if resolutions is None:
        resolutions = [48, 64, 96] if quick else [128, 256, 384]
    end_time = 0.5 if quick else 8.0
    rows = []
    for nx in resolutions:
        ours = functools.partial(l2_error_sbdf2, nx, end_time=end_time)
        ours_error, ours_steps = ours()  # compiles the kernels outside the timing
        peer_run = pm.bm7_pypde(pde, nx, end_time)
        peer_error = peer_run()  # compiles py-pde's stepper
        # pfdem's run takes a few ms: a sample of back-to-back runs lasting about one py-pde
        # run (at most MAX_SAMPLE_S), so that both sides of a pair see the same share of a
        # loaded machine's cores; times and ratios are per run
        ours_s = min(_timed(ours)[0] for _ in range(3))
        peer_s = _timed(peer_run)[0]
        runs = max(1, min(round(peer_s / ours_s), math.ceil(MAX_SAMPLE_S / ours_s)))
        timing = _per_run(alternate_ratio(functools.partial(_repeated, ours, runs), peer_run), runs)
        error_ratio = ours_error / peer_error
        equal = error_ratio <= 1.0 + EQUAL_ERROR_TOLERANCE
        rows.append(
            {
                "nx": nx,
                "pfdem_scheme": "sbdf2",
                "pfdem_l2": ours_error,
                "peer_l2": peer_error,
                "error_ratio": error_ratio,
                "equal_error": bool(equal),
                "pfdem_steps": ours_steps,
                "pfdem_runs_per_sample": runs,
                "peer_steps": pm.bm7_explicit_steps(nx, end_time),
                **timing,
                "goal": IMEX_GOAL,
                "goal_met": bool(equal and timing["ratio"] >= IMEX_GOAL),
            }
        )
    return rows


LARGE_SIZES = {"fipy": 512, "py-pde": 256}
"""Largest stiff-diffusion size of each peer in the default run; beyond it a run takes minutes
on 2 cores (FiPy 1024² ≈ 10 min, py-pde 512² ≈ 3 min, 1024² ≈ 11 min: docs/performance.md),
so those sizes run only with ``large`` (``pfdem bench --peers --large``), one pair each."""


def _one_pair(ours: Callable[[], Any], peer: Callable[[], Any]) -> tuple[dict[str, Any], float]:
    """One alternated pair (ours, then the peer) for a size where a run takes minutes: the
    timing fields of :func:`alternate_ratio` and the max difference of the two solutions."""
    a, reference = _timed(ours)
    b, solution = _timed(peer)
    timing = {
        "ratio": b / a,
        "spread": None,
        "pairs": 1,
        "ratios": [b / a],
        "stable": False,
        "pfdem_best_s": a,
        "peer_best_s": b,
    }
    return timing, float(np.max(np.abs(solution - reference)))


def stiff_floor(n: int) -> dict[str, Any]:
    """pfdem's stiff-diffusion step on n² (:func:`pfdem.bench.peer_models.stiff_pfdem`, after
    its factorisation) against its memory floor: a step reads the factor once (SuperLU:
    nnz(L+U) × 16 B, value + index; envelope Cholesky: its values twice, forward and
    backward) at the copy rate of an array of the factor's size, both measured now.
    ``step_s`` is the best of 5 steps."""
    from pfdem.bench.diffusion_solve import packing_map
    from pfdem.bench.timing import best_time, copy_bandwidth_bytes_per_s
    from pfdem.diffusion import make_diffusion_solver
    from pfdem.grid import Grid

    solver = make_diffusion_solver("lu", Grid((n, n)))
    solver.set_diffusivity(packing_map(n))
    c = np.ones((n, n))
    solver.step(c, 1.0)  # factorises
    step = best_time(lambda: solver.step(c, 1.0), repeat=5)
    factor = solver._prepared(1.0)
    if hasattr(factor, "L"):
        kind, read, stored = "SuperLU", (factor.L.nnz + factor.U.nnz) * 16, None
    else:
        kind, stored = "envelope Cholesky", factor.nnz * 8
        read = 2 * stored
    bandwidth = copy_bandwidth_bytes_per_s(read)
    floor = read / bandwidth
    return {
        "factor": kind,
        "factor_MiB": (read if stored is None else stored) / 2**20,
        "bytes_read_per_step": read,
        "copy_bandwidth_GB_per_s": bandwidth / 1e9,
        "step_s": step,
        "floor_step_s": floor,
        "step_over_floor": step / floor,
    }


def stiff_diffusion_comparison(
    quick: bool = False,
    large: bool = False,
    sizes: list[int] | None = None,
    peer_names: tuple[str, ...] = ("fipy", "py-pde"),
) -> dict[str, Any]:
    """100 implicit steps on the packing map: max difference, then ``t_peer/t_pfdem``.

    Each size also gets pfdem's step time against its memory floor (:func:`stiff_floor`,
    under ``pfdem_floor``; the runs' times include assembling and factorising once). Sizes
    above :data:`LARGE_SIZES` are skipped unless ``large``; then they run one pair
    (:func:`_one_pair`), the difference taken from that pair's solutions. ``sizes`` and
    ``peer_names`` select rows (e.g. only the large ones: ``sizes=[1024],
    peer_names=("fipy",)``).
    """
    from pfdem.bench import peer_models as pm

    if sizes is None:
        sizes = [32, 64] if quick else [256, 512, 1024]
    steps = 5 if quick else 100
    out: dict[str, Any] = {"sizes": sizes, "steps": steps, "dt": 1.0, "large": large}
    out["pfdem_floor"] = {str(n): stiff_floor(n) for n in sizes}
    runners = {"fipy": pm.stiff_fipy, "py-pde": pm.stiff_pypde}
    for name in peer_names:
        runner = runners[name]
        module = import_peer(name)
        if module is None:
            out[name] = _skipped(name)
            continue
        rows = []
        for n in sizes:
            beyond = not quick and n > LARGE_SIZES[name]
            if beyond and not large:
                rows.append({"n": n, "skipped": "minutes per run: pfdem bench --peers --large"})
                continue
            ours = pm.stiff_pfdem(n, steps)
            peer = runner(module, n, steps)
            if beyond:
                ours()  # its compiled kernels loaded before the pair
                timing, difference = _one_pair(ours, peer)
            else:
                reference = ours()
                difference = float(np.max(np.abs(peer() - reference)))
                timing = alternate_ratio(ours, peer)
            rows.append(
                {
                    "n": n,
                    "max_difference": difference,
                    **timing,
                    "load_average_1min": os.getloadavg()[0],
                }
            )
        out[name] = {"rows": rows}
    return out


def stiff_diffusion_benchmark(quick: bool = False, large: bool = False) -> dict[str, Any]:
    """``pfdem bench --only peer_stiff_diffusion [--large]``: the stiff-diffusion comparison
    of the peers run alone (its large sizes take most of an hour on 2 cores)."""
    load_before = os.getloadavg()
    result = stiff_diffusion_comparison(quick, large)
    return {**result, **_smallest_ratio_report(_all_ratios(result), load_before)}


def coupled_comparison(quick: bool = False) -> dict[str, Any]:
    """Indentation equations (plane, frozen maps): front rates, then ``t_peer/t_pfdem``."""
    from pfdem.bench import peer_models as pm

    problem = pm.coupled_problem(quick)
    ours = pm.coupled_pfdem(problem)
    rate = ours()
    fine = pm.coupled_pfdem(problem, refine=2)()
    out: dict[str, Any] = {
        "grid": list(problem.grid.shape),
        "steps": problem.steps,
        "dt": problem.dt,
        "pfdem_front_rate": rate,
        "pfdem_rate_vs_half_step": abs(rate - fine) / abs(fine),
        "pfdem_floor": coupled_floor(problem),
    }
    fipy = import_peer("fipy")
    if fipy is None:
        out["fipy"] = _skipped("fipy")
    else:
        peer = pm.coupled_fipy(fipy, problem)
        peer_rate = peer()
        timing = alternate_ratio(ours, peer)
        out["fipy"] = {
            "front_rate": peer_rate,
            "rate_vs_pfdem": abs(peer_rate - rate) / abs(rate),
            **timing,
        }
    pde = import_peer("py-pde")
    if pde is None:
        out["py-pde"] = _skipped("py-pde")
    else:
        extrapolate = pm.coupled_pypde(pde, problem)
        t_ours = min(_timed(ours)[0] for _ in range(3))
        t_peer = extrapolate()
        out["py-pde"] = {
            "ratio": t_peer / t_ours,
            "extrapolated": True,
            "explicit_steps": pm.coupled_pypde.explicit_steps,  # type: ignore[attr-defined]
            "sampled_steps": min(pm.coupled_pypde.explicit_steps, pm.PYPDE_SAMPLE_STEPS),  # type: ignore[attr-defined]
            "pfdem_best_s": t_ours,
            "peer_extrapolated_s": t_peer,
        }
    return out


def _all_ratios(result: dict[str, Any]) -> list[float]:
    ratios: list[float] = []
    for entry in result.values():
        if isinstance(entry, dict):
            if "ratio" in entry:
                ratios.append(entry["ratio"])
            for row in [*entry.get("rows", []), *entry.get("imex_rows", [])]:
                if "ratio" in row:
                    ratios.append(row["ratio"])
    return ratios


def _smallest_ratio_report(
    ratios: list[float], load_before: tuple[float, float, float]
) -> dict[str, Any]:
    """The bench line of a peers comparison: its smallest ratio t_peer / t_pfdem (no target:
    the peers are reported, not judged) and the load average before and after."""
    smallest = min(ratios) if ratios else math.nan
    return {
        "value": smallest,
        "unit": "smallest t_peer / t_pfdem (above 1: pfdem faster)",
        "baseline": 1.0,
        "baseline_is": "equal time",
        "ratio": smallest,
        "target": None,
        "passed": None,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
    }


def peers_benchmark(quick: bool = False, large: bool = False) -> dict[str, Any]:
    """The three comparisons in one run; ``value`` is the smallest ratio measured. ``large``:
    also the stiff-diffusion sizes that take minutes per run (:data:`LARGE_SIZES`)."""
    load_before = os.getloadavg()
    parts = {
        "bm7": bm7_comparison(quick),
        "stiff_diffusion": stiff_diffusion_comparison(quick, large),
        "coupled": coupled_comparison(quick),
    }
    ratios = [r for part in parts.values() for r in _all_ratios(part)]
    return {
        **parts,
        **_smallest_ratio_report(ratios, load_before),
        "repeat_rule": (
            f"alternate pairs; stop when the last 3 ratios are within {SPREAD_TARGET} of "
            f"their median (>= {MIN_PAIRS} pairs), else at {MAX_PAIRS} pairs or "
            f"{TIME_BUDGET_S:.0f} s"
        ),
    }
