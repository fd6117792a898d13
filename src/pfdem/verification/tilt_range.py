"""How far a flat front departs from the travelling wave as the tilt grows past the barrier.

The evidence behind :data:`pfdem.phasefield.tilt.TRAVELLING_WAVE_LIMIT` (the tilt beyond
which the run preflight warns). Same equation and strip as the ``front_velocity`` case
(internal units L = h = 1, prescribed uniform tilt e):

    ∂η/∂t = κ ∂²η/∂x² - 2h η(1-η)(1-2η) - 6e η(1-η),

whose travelling wave is η = ½[1 - tanh((x - x₀ + v t)/δ)], v = 3 L e δ, δ = √(2κ/h),
10-90 % width 2 atanh(0.8) δ = 2.197 δ. For |e| > h/3 the solid ahead of the front is unstable;
the front stays this wave up to |e| = 2h/3 and is "pulled" beyond (speed 2 L √(κ(6|e| - 2h)),
see :data:`~pfdem.phasefield.tilt.TRAVELLING_WAVE_LIMIT`).

Set-up: the solid starts with a steep leading edge, η = 1 exactly beyond ``STEEP_EDGE``
thicknesses ahead of the 0.5 level, as in every run (the deep solid is η = 1 to round-off).
With the tanh tail kept to round-off instead (``steep=False``), an unstable solid takes its
speed from the tail (data decaying like e^{-2x/δ} move at 3 L e δ for any e) until the front
reaches the depth where the tail has rounded to 1: the speed then agrees with the formula
while telling nothing about the interface. The front recedes ``travel``
thicknesses at a fixed step, ``step_fraction`` × the model's stability step; the speed is
the slope of ∫η dx over the second half of the travel, the width and the largest difference
from the tanh profile through the final 0.5 crossing are read at the end.

``--run DIR`` reads a coupled run's snapshots instead and prints the largest tilt
e_d = k (a_s - c/c_eq) on its interface cells (0.05 < η < 0.95), i.e. the tilt its fronts
actually met, against the estimate the preflight warned about.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pfdem.config import load_config
from pfdem.io.run_data import read_snapshot
from pfdem.io.run_folder import RunFolder
from pfdem.phasefield.free_energy import equilibrium_profile, front_speed, selected_front_speed
from pfdem.phasefield.tilt import coupled_tilt
from pfdem.scenarios.common import kinetic_factor
from pfdem.verification.flat_interface import BARRIER_HEIGHT, make_model, make_strip

STEEP_EDGE = 2.0
"""The solid is η = 1 exactly beyond this many thicknesses ahead of the initial front."""

LIQUID_MARGIN = 6.0
SOLID_MARGIN = 10.0
"""Thicknesses of strip beyond the front's start (liquid) and its end (solid)."""

TANH_WIDTH_FACTOR = 2.0 * math.atanh(0.8)
"""10-90 % width of the tanh profile in thicknesses δ (2.197)."""

TILTS = (0.1, 0.3, 0.5, 2.0 / 3.0, 0.8, 1.0, 1.5, 2.0, 4.0)
"""Tilts e/h of the default table."""


@dataclass(frozen=True)
class Departure:
    """The front after its travel, relative to the travelling wave.

    Attributes
    ----------
    speed_error : v_h / (3 L e δ) - 1
    width_change : (10-90 % width) / (2.197 δ) - 1
    profile_error : max |η - ½[1 - tanh((x - x_½)/δ)]|, x_½ the 0.5 crossing
    theory_speed_error : the same speed error predicted by the steep front's theory,
        :func:`~pfdem.phasefield.free_energy.selected_front_speed` / (3 L e δ) - 1 (0 up
        to 2h/3, the pulled front beyond; reached only slowly, as 1/t)
    """

    speed_error: float
    width_change: float
    profile_error: float
    theory_speed_error: float


def _crossing(x: NDArray[np.float64], eta: NDArray[np.float64], level: float) -> float:
    """Coordinate of the last crossing of ``level`` going up x (solid at low x)."""
    i = int(np.nonzero(eta > level)[0][-1])
    return float(x[i] + (eta[i] - level) / (eta[i] - eta[i + 1]) * (x[i + 1] - x[i]))


def front_departure(
    tilt: float,
    interface_width_cells: float = 12.0,
    travel_thicknesses: float = 24.0,
    step_fraction: float = 0.1,
    steep: bool = True,
) -> Departure:
    """Run the steep-edged front under ``tilt`` (e/h, > 0) and compare it with the wave.

    Parameters
    ----------
    tilt : prescribed e in units of h (> 0: the front recedes into the solid)
    interface_width_cells : w (δ = w / 2.22 cells)
    travel_thicknesses : distance the front recedes at the wave speed [δ]
    step_fraction : the fixed step as a fraction of the model's first suggested (stability) step
    steep : cut the solid to η = 1 beyond :data:`STEEP_EDGE` thicknesses (False: keep the tanh
        tail to round-off)
    """
    if tilt <= 0:
        raise ValueError(f"tilt must be > 0 (the front recedes into the solid), got {tilt!r}")
    strip = make_strip(interface_width_cells, LIQUID_MARGIN + travel_thicknesses + SOLID_MARGIN)
    delta = strip.thickness
    start = float(round((SOLID_MARGIN + travel_thicknesses) * delta))
    eta = equilibrium_profile(strip.x - start, strip.kappa, BARRIER_HEIGHT)
    if steep:
        eta[strip.x < start - STEEP_EDGE * delta] = 1.0
    model = make_model(strip, eta, prescribed_tilt=tilt)
    exact = front_speed(tilt, 1.0, strip.kappa, BARRIER_HEIGHT)
    dt = model.suggest_dt() * step_fraction
    steps = math.ceil(travel_thicknesses * delta / exact / dt)
    every = max(steps // 40, 1)
    times: list[float] = []
    solid: list[float] = []
    for k in range(steps):
        model.step(dt)
        if k % every == 0 or k == steps - 1:
            times.append(model.time)
            solid.append(strip.grid.integrate(model.eta[0]))
    t = np.array(times)
    keep = t >= 0.5 * t[-1]
    speed = -float(np.polyfit(t[keep], np.array(solid)[keep], 1)[0])
    x, final = strip.x, model.eta[0][:, 0]
    width = _crossing(x, final, 0.1) - _crossing(x, final, 0.9)
    wave = equilibrium_profile(x - _crossing(x, final, 0.5), strip.kappa, BARRIER_HEIGHT)
    return Departure(
        speed_error=speed / exact - 1.0,
        width_change=width / (TANH_WIDTH_FACTOR * delta) - 1.0,
        profile_error=float(np.max(np.abs(final - wave))),
        theory_speed_error=selected_front_speed(tilt, 1.0, strip.kappa, BARRIER_HEIGHT) / exact
        - 1.0,
    )


INTERFACE_BAND = (0.05, 0.95)
"""η range of the cells counted as interface by :func:`run_interface_tilts`."""


def run_interface_tilts(folder: Path) -> list[tuple[float, float]]:
    """(time [s], largest e_d / h on interface cells) of every snapshot of a coupled run.

    e_d = k (a_s - c/c_eq) (:func:`~pfdem.phasefield.tilt.coupled_tilt`) with the run's k_diss,
    k_prec rescaled as the model does; interface cells have some η in :data:`INTERFACE_BAND`.
    """
    config = load_config(folder / "config.toml")
    chem = config.chemistry
    cell = getattr(config.scenario, "cell_size_m", None)
    factor = 1.0 if cell is None else kinetic_factor(config, float(cell))
    h = config.phase_field.barrier_height
    out: list[tuple[float, float]] = []
    for path in RunFolder(folder).snapshot_paths():
        snap = read_snapshot(path)
        if "a_s" not in snap.fields:
            raise ValueError(f"{path} has no a_s field: not a coupled run")
        eta, c = snap.fields["eta"], snap.fields["c"] / chem.c_eq_mol_per_m3
        tilt = coupled_tilt(c, snap.fields["a_s"], chem.k_diss * factor, chem.k_prec * factor)
        low, high = INTERFACE_BAND
        interface = ((eta > low) & (eta < high)).any(axis=0)
        largest = float(np.max(np.abs(tilt[interface]))) if interface.any() else 0.0
        out.append((snap.time_s, largest / h))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Print the departure table: ``python -m pfdem.verification.tilt_range``."""
    parser = argparse.ArgumentParser(
        prog="python -m pfdem.verification.tilt_range",
        description="Flat front vs the travelling wave as the tilt e/h grows (steep edge).",
    )
    parser.add_argument("--widths", type=float, nargs="+", default=[12.0, 6.0])
    parser.add_argument("--tilts", type=float, nargs="+", default=list(TILTS))
    parser.add_argument("--travel", type=float, default=24.0, help="travel [thicknesses]")
    parser.add_argument(
        "--step-fraction", type=float, default=0.1, help="fixed step / stability step"
    )
    parser.add_argument(
        "--keep-tail", action="store_true", help="keep the tanh tail (no steep edge)"
    )
    parser.add_argument(
        "--run", type=Path, help="a coupled run folder: the tilt on its interface cells"
    )
    args = parser.parse_args(argv)
    if args.run is not None:
        print("| time [s] | max abs(e_d)/h on interface cells |")
        print("|---|---|")
        for time_s, tilt in run_interface_tilts(args.run):
            print(f"| {time_s:.4g} | {tilt:.3g} |")
        return 0
    print(
        "| w | e/h | speed vs 3Leδ | theory (steep front) | 10-90 % width vs 2.197δ "
        "| max abs(η - tanh) |"
    )
    print("|---|---|---|---|---|---|")
    for width in args.widths:
        for tilt in args.tilts:
            d = front_departure(
                tilt, width, args.travel, args.step_fraction, steep=not args.keep_tail
            )
            print(
                f"| {width:g} | {tilt:.3g} | {100 * d.speed_error:+.2f} % | "
                f"{100 * d.theory_speed_error:+.1f} % | {100 * d.width_change:+.2f} % | "
                f"{d.profile_error:.2g} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
