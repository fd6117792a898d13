"""Scenarios: geometry, zones, initial state and measures of each kind of run.

Each scenario module defines a config section class and a :class:`~pfdem.scenarios.base.Scenario`
subclass; it is registered here by name (the value of ``run.scenario``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pfdem.config import Section
    from pfdem.scenarios.base import Scenario

_MODULES: dict[str, str] = {
    "grain_on_plate": "pfdem.scenarios.grain_on_plate",
    "indentation": "pfdem.scenarios.indentation",
    "packing": "pfdem.scenarios.packing",
    "planar_front": "pfdem.scenarios.planar_front",
}


def scenario_names() -> list[str]:
    return sorted(_MODULES)


def scenario_class(name: str) -> type[Scenario]:
    """The Scenario subclass registered as ``name`` (KeyError if unknown)."""
    module = importlib.import_module(_MODULES[name])
    cls: type[Scenario] = module.SCENARIO
    return cls


def scenario_section(name: str) -> type[Section]:
    return scenario_class(name).section
