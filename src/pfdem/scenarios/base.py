"""What every scenario provides to the driver (:class:`pfdem.driver.simulation.Simulation`)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from pfdem.config import Config, Section
from pfdem.io.run_data import Snapshot
from pfdem.io.run_folder import FieldSpec
from pfdem.io.vtk_series import ExtraVtkWriter
from pfdem.phasefield.model import PhaseFieldModel
from pfdem.units import Scaling


class Scenario(ABC):
    """A configured run: its phase-field model, scaling, hooks and measures.

    Subclasses set ``name`` and ``section`` and build ``self.model`` and ``self.scaling`` in
    ``__init__``. Hooks run around each step; measures return SI values.
    """

    name: ClassVar[str]
    section: ClassVar[type[Section]]
    checkpoint_scalars: ClassVar[tuple[str, ...]] = ()
    """Attributes (numbers) saved in checkpoints beside the model's state."""
    model: PhaseFieldModel
    scaling: Scaling

    def __init__(self, config: Config) -> None:
        self.config = config

    @classmethod
    def grid_cells(cls, config: Config) -> int | None:
        """Cells of the grid ``config`` would build, computed without allocating anything
        (for the memory estimate checked before a run starts); None if not known."""
        return None

    @classmethod
    def largest_solid_activity(cls, config: Config) -> tuple[float, str] | None:
        """Largest a_s = exp(P V_m/(R T)) the run is expected to apply, from ``config`` alone,
        and the keys and values that set it (for the tilt check before a run starts); None
        if the scenario applies no load or its pressures are only known once it runs."""
        return None

    # -- hooks ------------------------------------------------------------------------------
    def before_step(self, dt: float) -> None:  # noqa: B027 - optional hook
        """Called before each step of internal length ``dt`` (update maps, evacuate ...)."""

    def after_step(self) -> None:  # noqa: B027 - optional hook
        """Called after each step."""

    def should_stop(self) -> str | None:
        """A reason to stop early (e.g. the front reached the boundary), or None."""
        return None

    def step_bound(self) -> float | None:
        """The longest next step (internal time) the scenario's own time scales allow, or
        None. The driver hands it to :meth:`~pfdem.phasefield.model.PhaseFieldModel.
        suggest_dt`, which never shortens a step below the explicit scheme's limit for it:
        it binds the schemes whose step is chosen for accuracy (``semi_implicit``,
        ``imex_rk2``), e.g. a steering that acts once per step."""
        return None

    # -- measures ---------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        return self.scaling.time_to_si(self.model.time)

    @abstractmethod
    def measure(self) -> dict[str, float]:
        """One row of series.csv (SI, column names with units); must include ``time_s``."""

    @abstractmethod
    def summary(self, series: list[dict[str, float]]) -> dict[str, Any]:
        """Scalar results (SI, keys with units) from the run's series and final state."""

    @abstractmethod
    def snapshot(self) -> tuple[dict[str, NDArray[np.float64]], dict[str, FieldSpec]]:
        """Coordinates and fields (SI) of a netCDF snapshot."""

    def model_fields(self, dims: tuple[str, str], solid: str) -> dict[str, FieldSpec]:
        """η, c, a_s and κ_c of the model in SI, on the spatial ``dims`` of the snapshot."""
        m, scale = self.model, self.scaling
        return {
            "eta": FieldSpec(m.eta, ("phase", *dims), "1", f"phase field of the {solid}"),
            "c": FieldSpec(scale.concentration_to_si(m.c), dims, "mol/m^3", "solute concentration"),
            "a_s": FieldSpec(m.solid_activity, dims, "1", "solid activity"),
            "kappa_c": FieldSpec(
                scale.diffusivity_to_si(m.diffusivity), dims, "m^2/s", "solute diffusivity"
            ),
        }

    def snapshot_attrs(self) -> Mapping[str, Any]:
        return {"scenario": self.name, "geometry": self.model.grid.geometry}

    @staticmethod
    def figure_frame(snapshot: Snapshot) -> Snapshot | None:
        """What the run's figures need of every snapshot (e.g. a movie's frame), reduced from
        it; None (the default, for every snapshot): they need only the first and the last.

        The driver keeps it for each snapshot it writes (:attr:`RunRecord.frames
        <pfdem.io.run_data.RunRecord.frames>`); the scenario's figure module applies the same
        function to each snapshot of the folder for ``pfdem plot`` (its ``figure_frame``).
        """
        return None

    def extra_vtk_writer(self) -> ExtraVtkWriter | None:
        """This snapshot's own VTK datasets (beyond the fields' image data), as a writer bound
        to the state now: ``writer(stem)`` writes files named ``stem.name`` + any suffix and
        returns them by series name. None: no such datasets (the default).

        Called at every snapshot of a run with ``output.vtk`` (:mod:`pfdem.io.vtk_series`);
        the writer runs later, on the run folder's background writer, so it must hold what it
        writes and not read the scenario when called. The run folder moves each file onto
        ``fields/<series>_NNNN<suffix>`` and indexes it in ``fields/<series>.pvd``.
        """
        return None

    # -- checkpoints ------------------------------------------------------------------------
    def state_dict(self) -> dict[str, Any]:
        state = {f"model.{k}": v for k, v in self.model.state_dict().items()}
        state.update({f"{self.name}.{k}": getattr(self, k) for k in self.checkpoint_scalars})
        return state

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        self.model.load_state_dict(
            {k.removeprefix("model."): v for k, v in state.items() if k.startswith("model.")}
        )
        for k in self.checkpoint_scalars:
            setattr(self, k, type(getattr(self, k))(state[f"{self.name}.{k}"]))

    def mass(self) -> float:
        """Conserved quantity ∫(c + β Σ η) in internal units (for the balance check)."""
        return self.model.conserved_mass()

    def mass_sources(self) -> float:
        """Net amount removed through open boundaries so far (internal units); 0 if closed."""
        return 0.0
