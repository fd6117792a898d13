"""Scenarios: geometry, zones, initial state and measures of each kind of run.

Each scenario module defines a config section class and a :class:`~pfdem.scenarios.base.Scenario`
subclass ``SCENARIO``; it is registered by name (the value of ``run.scenario``) in
:mod:`pfdem.config.registry`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pfdem.config.registry import scenario_module, scenario_names, scenario_section

if TYPE_CHECKING:
    from pfdem.scenarios.base import Scenario

__all__ = ["scenario_class", "scenario_names", "scenario_section"]


def scenario_class(name: str) -> type[Scenario]:
    """The Scenario subclass registered as ``name`` (KeyError if unknown)."""
    cls: type[Scenario] = scenario_module(name).SCENARIO
    return cls
