"""The scenario registry: each ``run.scenario`` name and the module that defines it.

It sits below its users (config validation, the driver, the CLI, the scenarios package):
a scenario module is imported by name only when asked for, so nothing here imports
:mod:`pfdem.scenarios` and the imports flow one way (scenarios → config).
"""

from __future__ import annotations

import importlib
from types import ModuleType

from pfdem.config.fields import Section

SCENARIO_MODULES: dict[str, str] = {
    "grain_on_plate": "pfdem.scenarios.grain_on_plate",
    "indentation": "pfdem.scenarios.indentation",
    "packing": "pfdem.scenarios.packing",
    "planar_front": "pfdem.scenarios.planar_front",
}
"""Scenario name → module defining ``SCENARIO`` (its Scenario subclass)."""


def scenario_names() -> list[str]:
    """Every registered scenario name, sorted."""
    return sorted(SCENARIO_MODULES)


def scenario_module(name: str) -> ModuleType:
    """The module of scenario ``name`` (KeyError if unknown)."""
    return importlib.import_module(SCENARIO_MODULES[name])


def scenario_section(name: str) -> type[Section]:
    """The config section class of scenario ``name`` (KeyError if unknown)."""
    section: type[Section] = scenario_module(name).SCENARIO.section
    return section
