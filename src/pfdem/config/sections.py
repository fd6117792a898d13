"""The common config sections: ``[run]``, ``[phase_field]``, ``[chemistry]``, ``[numerics]``,
``[output]``."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pfdem.config.fields import Section, param


@dataclass(frozen=True)
class RunSection(Section):
    """What to run and for how long."""

    section_name: ClassVar[str] = "run"
    scenario: str = param(doc="registered scenario name (see `pfdem run --help`)")
    end_time_s: float = param(doc="simulated time to reach [s]", gt=0.0, resume_safe=True)
    seed: int = param(0, doc="seed of every random draw of the run", ge=0)
    max_steps: int = param(10_000_000, doc="hard cap on time steps", gt=0, resume_safe=True)


@dataclass(frozen=True)
class PhaseFieldSection(Section):
    """Allen-Cahn parameters (paper eqs. 1-2)."""

    section_name: ClassVar[str] = "phase_field"
    barrier_height: float = param(
        1.0, doc="double-well height h [J/m^3, taken dimensionless as in the paper]", gt=0.0
    )
    mobility_per_s: float = param(
        1.0 / 86400.0,
        doc="Allen-Cahn mobility L [1/s]; the paper's figures use 1 per day (REFERENCE §1)",
        gt=0.0,
    )
    interface_width_cells: float = param(
        6.0,
        doc="interface width w in cells; kappa = h (w dx)^2 / 9.86 (10-90 % width ~ w)",
        ge=3.0,
    )


@dataclass(frozen=True)
class ChemistrySection(Section):
    """Dissolution / precipitation kinetics and solute (paper eqs. 3-5)."""

    section_name: ClassVar[str] = "chemistry"
    c_eq_mol_per_m3: float = param(730.0, doc="solubility c_eq [mol/m^3]", gt=0.0)
    molar_volume_m3_per_mol: float = param(
        2.2e-5, doc="molar volume V_m = 1/beta [m^3/mol]", gt=0.0
    )
    gas_constant_j_per_mol_k: float = param(8.32, doc="gas constant R [J/(mol K)]", gt=0.0)
    temperature_k: float = param(623.0, doc="temperature T [K]", gt=0.0)
    k_diss: float = param(
        0.5, doc="dissolution kinetics k_diss [dimensionless tilt amplitude]", ge=0.0
    )
    k_prec: float = param(
        0.05, doc="precipitation kinetics k_prec [dimensionless tilt amplitude]", ge=0.0
    )
    kinetics_reference_cell_m: float | None = param(
        None,
        doc=(
            "cell size at which k_diss/k_prec hold [m]; when set, e_d is rescaled by "
            "reference/dx (paper appendix, e_d^j = e_d^i m^i/m^j) so front kinetics do not "
            "depend on the mesh"
        ),
        gt=0.0,
    )


@dataclass(frozen=True)
class NumericsSection(Section):
    """Time stepping and linear solvers."""

    section_name: ClassVar[str] = "numerics"
    diffusion_solver: str = param("lu", doc="implicit solute solver", choices=("lu", "amg"))
    diffusion_theta: float = param(
        1.0,
        doc="theta of the solute theta-scheme (1 backward Euler, 0.5 Crank-Nicolson)",
        ge=0.5,
        le=1.0,
    )
    allen_cahn_scheme: str = param(
        "explicit",
        doc=(
            "Allen-Cahn time scheme: explicit (forward Euler), semi_implicit (local eta-c "
            "exchange at the end of the step, drops its term from the stability limit) or "
            "imex_rk2 (second-order IMEX Runge-Kutta, Laplacian and exchange implicit: no "
            "stability limit, step from max_eta_change and dt_max_s only); for both implicit "
            "schemes a steered scenario bounds the step by its own time scales "
            "(indentation: the evacuation period), never below the explicit step"
        ),
        choices=("explicit", "semi_implicit", "imex_rk2"),
    )
    stability_safety: float = param(
        0.8, doc="fraction of the explicit Allen-Cahn stability limit used as step", gt=0.0, le=1.0
    )
    dt_max_s: float | None = param(None, doc="user cap on the time step [s]", gt=0.0)
    max_eta_change: float = param(
        0.05,
        doc=(
            "accuracy limit: largest change of any eta in one step (the only step rule of "
            "allen_cahn_scheme = imex_rk2 besides dt_max_s and the scenario's step bound)"
        ),
        gt=0.0,
        le=0.5,
    )
    amg_tolerance: float = param(
        1e-4,
        doc=(
            "accuracy of each AMG-CG solute step relative to the step's diffusive change: CG "
            "stops when its error bound (volume-weighted L2) is below amg_tolerance times that "
            "change (the solute balance is made exact after the solve, whatever the tolerance)"
        ),
        gt=0.0,
        lt=1e-3,
    )


@dataclass(frozen=True)
class OutputSection(Section):
    """What the run writes and how often (intervals in simulated seconds)."""

    section_name: ClassVar[str] = "output"
    series_interval_s: float | None = param(
        None, doc="interval of series.csv rows [s]; default end_time/200", gt=0.0, resume_safe=True
    )
    snapshot_interval_s: float | None = param(
        None,
        doc="interval of netCDF field snapshots [s]; default end_time/10",
        gt=0.0,
        resume_safe=True,
    )
    checkpoint_interval_s: float | None = param(
        None,
        doc=(
            "interval of checkpoints [s]; default end_time/20, then none less than 1 s of "
            "wall time after the last (the first and last always written)"
        ),
        gt=0.0,
        resume_safe=True,
    )
    vtk: bool = param(
        True, doc="also write VTK image data (.vti) of each snapshot", resume_safe=True
    )
    figures: bool = param(
        True, doc="draw the scenario's figures at the end of the run", resume_safe=True
    )
    progress: bool = param(
        True, doc="show a progress bar with simulated time and ETA", resume_safe=True
    )


COMMON_SECTIONS: tuple[type[Section], ...] = (
    RunSection,
    PhaseFieldSection,
    ChemistrySection,
    NumericsSection,
    OutputSection,
)
