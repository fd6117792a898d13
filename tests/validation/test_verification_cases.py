"""Every ``pfdem verify`` case in quick mode, against the thresholds of issue 2.

The thresholds are written here as the issue states them (2 %, order 1.8, drift 1e-10), so a
change of a constant in the case modules cannot loosen the test silently.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from typing import Any

import numpy as np
import pytest

from pfdem.diffusion import DiffusionSolver
from pfdem.verification import registry
from pfdem.verification.cli import add_verify_parser, format_table, verify_main
from pfdem.verification.convergence import observed_order, pairwise_orders
from pfdem.verification.diffusion_modes import (
    AXIAL_WAVENUMBER,
    INNER_DIFFUSIVITY,
    LAYER_BOUNDARY,
    OUTER_DIFFUSIVITY,
    eigenvalue,
    mode_shape,
)
from pfdem.verification.pfhub_bm7 import KAPPA, exact_solution, source_term

ISSUE_ORDER = 1.8
ISSUE_FRONT_SPEED_ERROR = 0.02
ISSUE_MASS_DRIFT = 1e-10


@pytest.fixture(scope="module")
def quick_results() -> dict[str, Any]:
    return registry.run_verification(quick=True)["cases"]


def test_every_registered_case_ran_and_passed(quick_results: dict[str, Any]) -> None:
    assert list(quick_results) == registry.case_names()
    required = {
        "tanh_profile",
        "front_velocity",
        "pfhub_bm7",
        "diffusion_cartesian",
        "diffusion_axisymmetric",
        "mass_conservation",
        "tilt_sign",
        "flat_precipitation",
        "flat_dissolution",
    }
    assert required <= set(quick_results)
    for name, record in quick_results.items():
        assert {"error", "threshold", "passed"} <= set(record), name
        assert record["passed"], f"{name} failed: {record}"
        assert record["error"] <= record["threshold"], name


def _assert_converges(record: dict[str, Any]) -> None:
    assert len(record["resolutions"]) >= 3
    assert record["order_threshold"] == ISSUE_ORDER
    assert record["order"] >= ISSUE_ORDER
    errors = record["errors"]
    assert all(a > b for a, b in itertools.pairwise(errors))


def test_tanh_profile(quick_results: dict[str, Any]) -> None:
    record = quick_results["tanh_profile"]
    _assert_converges(record)
    assert record["resolutions"][0] == 6.0
    assert record["error"] == record["errors"][0] <= 1e-2
    assert max(record["residual_rates"]) < 1e-10  # relaxed to round-off


def test_front_velocity(quick_results: dict[str, Any]) -> None:
    record = quick_results["front_velocity"]
    _assert_converges(record)
    assert record["threshold"] == ISSUE_FRONT_SPEED_ERROR
    assert record["resolutions"][:3] == [6.0, 12.0, 24.0]
    assert abs(record["relative_errors"][0]) < ISSUE_FRONT_SPEED_ERROR
    assert record["error"] == abs(record["relative_errors"][0])
    assert set(record["schemes"]) == {"explicit", "imex_rk2"}
    for scheme, run in record["schemes"].items():
        _assert_converges(run)
        assert abs(run["relative_errors"][0]) < ISSUE_FRONT_SPEED_ERROR, scheme
    assert record["schemes"]["explicit"]["errors"] == record["errors"]


def test_pfhub_bm7(quick_results: dict[str, Any]) -> None:
    record = quick_results["pfhub_bm7"]
    _assert_converges(record)
    assert record["end_time"] == 8.0
    assert set(record["schemes"]) == {"explicit", "imex_rk2", "sbdf2"}
    for run in record["schemes"].values():
        _assert_converges(run)
    for name in ("imex_rk2", "sbdf2"):
        imex = record["schemes"][name]
        # accuracy-driven step: an order of magnitude fewer steps, the same error within 5 %
        assert imex["steps"][-1] < 0.1 * 8.0 / (0.2 * (1.0 / 384) ** 2 / KAPPA), name
        np.testing.assert_allclose(imex["errors"], record["errors"], rtol=0.05, err_msg=name)
    # one solve per step at twice the step: half the steps of imex_rk2 where not capped
    assert record["schemes"]["sbdf2"]["steps"][1:] == [21, 42]


@pytest.mark.parametrize("name", ["diffusion_cartesian", "diffusion_axisymmetric"])
def test_diffusion_every_solver_and_scheme(quick_results: dict[str, Any], name: str) -> None:
    record = quick_results[name]
    assert record["order"] >= ISSUE_ORDER
    runs = record["runs"]
    solvers = {key.split("/")[0] for key in runs}
    assert solvers == set(DiffusionSolver.registry) >= {"lu", "amg"}
    for key, run in runs.items():
        _assert_converges(run)
        assert run["order"] >= ISSUE_ORDER, key
    # the two solvers solve the same linear systems
    for scheme in ("backward_euler", "crank_nicolson"):
        np.testing.assert_allclose(
            runs[f"lu/{scheme}"]["errors"], runs[f"amg/{scheme}"]["errors"], rtol=1e-6
        )


def test_mass_conservation(quick_results: dict[str, Any]) -> None:
    record = quick_results["mass_conservation"]
    assert record["threshold"] == ISSUE_MASS_DRIFT
    assert record["steps"] == 1000
    assert {key.split("/")[1] for key in record["runs"]} >= {"lu", "amg"}
    for key, run in record["runs"].items():
        assert run["relative_drift"] < ISSUE_MASS_DRIFT, key
        assert run["tilt_max"] > 0.0 > run["tilt_min"], key
        assert run["dissolved_fraction"] > 1e-3, key
        assert run["precipitated_fraction"] > 1e-3, key
    assert record["dissolution"] and record["precipitation"]


def test_tilt_sign(quick_results: dict[str, Any]) -> None:
    record = quick_results["tilt_sign"]
    assert all(record["checks"].values()), record["checks"]
    runs = record["runs"]
    assert runs["dissolution"]["solid_change"] < 0.0 < runs["precipitation"]["solid_change"]
    assert runs["equilibrium"]["tilt_min"] == 0.0 == runs["equilibrium"]["tilt_max"]
    assert abs(runs["equilibrium"]["solid_change"]) <= 1e-10 * abs(
        runs["dissolution"]["solid_change"]
    )


def test_results_are_strict_json(quick_results: dict[str, Any]) -> None:
    text = json.dumps({"cases": quick_results}, allow_nan=False)
    assert json.loads(text)["cases"].keys() == quick_results.keys()
    n = len(quick_results)
    assert f"{n}/{n} passed" in format_table({"cases": quick_results})


# -- cross-checks of the exact solutions -----------------------------------------------------


def test_bm7_source_matches_finite_differences_of_the_exact_solution() -> None:
    x = np.linspace(0.013, 0.987, 41)
    y = np.linspace(0.011, 0.489, 29)
    t, step = 3.3, 1e-4

    def eta(xx: np.ndarray, yy: np.ndarray, tt: float) -> np.ndarray:
        return exact_solution(xx, yy, tt)

    centre = eta(x, y, t)
    d_dt = (eta(x, y, t + step) - eta(x, y, t - step)) / (2 * step)
    laplacian = (
        eta(x + step, y, t) + eta(x - step, y, t) + eta(x, y + step, t) + eta(x, y - step, t)
    ) / step**2 - 4 * centre / step**2
    well = 2 * centre * (1 - centre) * (1 - 2 * centre)
    residual = d_dt + well - KAPPA * laplacian
    source = source_term(x, y, t)
    assert np.max(np.abs(source)) > 0.5
    np.testing.assert_allclose(source, residual, atol=2e-4)


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_two_layer_mode_is_continuous_with_matched_flux(geometry: str) -> None:
    lam = eigenvalue(geometry)  # type: ignore[arg-type]
    assert lam > INNER_DIFFUSIVITY * AXIAL_WAVENUMBER**2
    a, h = LAYER_BOUNDARY, 1e-6

    def phi(v: float) -> float:
        return float(mode_shape(geometry, lam, np.array([v]))[0])  # type: ignore[arg-type]

    assert phi(a - 1e-12) == pytest.approx(phi(a + 1e-12), abs=1e-9)
    inner_flux = INNER_DIFFUSIVITY * (phi(a - h) - phi(a - 2 * h)) / h
    outer_flux = OUTER_DIFFUSIVITY * (phi(a + 2 * h) - phi(a + h)) / h
    assert inner_flux == pytest.approx(outer_flux, rel=1e-4, abs=1e-6)
    # zero flux at the outer wall; in the bulk D(φ'' + φ'/r) = -(λ - D m²) φ
    assert (phi(1.0 + h) - phi(1.0 - h)) / (2 * h) == pytest.approx(0.0, abs=1e-6)
    r, dr = 0.7, 1e-4
    second = (phi(r + dr) - 2 * phi(r) + phi(r - dr)) / dr**2
    first = (phi(r + dr) - phi(r - dr)) / (2 * dr)
    curvature = first / r if geometry == "axisymmetric" else 0.0
    k2_squared = lam / OUTER_DIFFUSIVITY - AXIAL_WAVENUMBER**2
    assert second + curvature == pytest.approx(-k2_squared * phi(r), rel=1e-4)


def test_observed_order_of_an_exact_power_law() -> None:
    n = [6.0, 12.0, 24.0]
    errors = [3.0 * v**-2 for v in n]
    assert observed_order(n, errors) == pytest.approx(2.0)
    assert pairwise_orders(n, errors) == pytest.approx([2.0, 2.0])
    with pytest.raises(ValueError):
        observed_order(n, [1.0, 0.0, 1.0])


# -- command line ----------------------------------------------------------------------------


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="pfdem")
    add_verify_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["verify", *argv])


def test_cli_json_prints_one_object(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parse(["--json", "--case", "tilt_sign"])
    assert args.func is verify_main
    assert verify_main(args) == 0
    payload = json.loads(capsys.readouterr().out)
    assert list(payload) == ["cases"]
    assert list(payload["cases"]) == ["tilt_sign"]
    assert payload["cases"]["tilt_sign"]["passed"] is True


def test_cli_exit_codes(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    assert verify_main(_parse(["--case", "no_such_case"])) == 2
    assert "no_such_case" in capsys.readouterr().err

    def failing(quick: bool) -> dict[str, Any]:
        return {"error": math.inf, "threshold": 1.0, "passed": False}

    monkeypatch.setitem(registry.CASES, "always_fails", failing)
    assert verify_main(_parse(["--case", "always_fails"])) == 1
    assert "FAIL" in capsys.readouterr().out
    assert verify_main(_parse(["--json", "--case", "always_fails"])) == 1
    payload = json.loads(capsys.readouterr().out)
    assert payload["cases"]["always_fails"]["error"] is None  # inf is not JSON


ISSUE8_REMAINING = 0.01
ISSUE8_STRANDED = 0.01


@pytest.mark.parametrize("name", ["flat_precipitation", "flat_dissolution"])
def test_flat_surface_gives_up_its_excess_at_the_analytic_rate(
    quick_results: dict[str, Any], name: str
) -> None:
    record = quick_results[name]
    connected = record["maps"]["connected"]
    assert connected["remaining_fraction"] <= ISSUE8_REMAINING
    assert connected["stranded_fraction"] <= ISSUE8_STRANDED
    # the rate itself, not only the end state: within 10 % of the sharp-interface mode
    assert 0.9 < connected["fitted_over_analytic"] < 1.1
    # the defect the default map removes: the legacy map traps solute and throttles exchange
    legacy = record["maps"]["legacy"]
    assert legacy["remaining_fraction"] > 0.5 and legacy["stranded_fraction"] > ISSUE8_STRANDED


def test_analytic_exchange_time_limits() -> None:
    from pfdem.verification.flat_exchange import analytic_time

    # reaction-limited (D → ∞): τ = H / k_s; the series form H/k_s + H²/(3 D) for small Bi
    h, beta, delta, k = 100.0, 62.0, 2.7, 0.2
    k_s = 3 * beta * delta * k
    assert analytic_time(h, beta, delta, k, 1e12) == pytest.approx(h / k_s, rel=1e-6)
    assert analytic_time(h, beta, delta, k, 1e5) == pytest.approx(h / k_s + h**2 / 3e5, rel=2e-3)
