"""Run configuration: TOML files loaded into frozen, validated dataclasses.

A config file has one table per section. The common sections are ``[run]``,
``[phase_field]``, ``[chemistry]``, ``[numerics]`` and ``[output]``; the scenario named by
``run.scenario`` adds its own section of the same name (for example ``[planar_front]``).
Every value is in SI units; the unit is part of the field name (``_m``, ``_s``,
``_mol_per_m3`` ...) or stated in the field's ``doc``.

Validation happens on load: unknown keys are rejected with the list of valid ones, and a
value outside its range raises :class:`ConfigError` naming the key, the value and the
allowed range. Scenario sections add their cross-field checks in ``validate``.

Overrides use ``section.key=value`` strings (the CLI's ``--set``); the value is parsed as
TOML where possible (``1e-6``, ``true``, ``[1, 2]``) and otherwise taken as a string, then
converted to the field's declared type. An optional field is unset with ``none``.

The package is split by subject: :mod:`~pfdem.config.fields` (field declaration, conversion,
range checks, the :class:`Section` base), :mod:`~pfdem.config.sections` (the common
sections), :mod:`~pfdem.config.loading` (:class:`Config`, TOML loading and overrides) and
:mod:`~pfdem.config.reference` (docs/config.md). Everything public is re-exported here.
"""

from pfdem.config.fields import ConfigError, Section, param, require
from pfdem.config.loading import (
    Config,
    apply_overrides,
    config_from_mapping,
    load_config,
    parse_override,
    read_toml,
)
from pfdem.config.reference import reference_markdown
from pfdem.config.sections import (
    COMMON_SECTIONS,
    ChemistrySection,
    NumericsSection,
    OutputSection,
    PhaseFieldSection,
    RunSection,
)

__all__ = [
    "COMMON_SECTIONS",
    "ChemistrySection",
    "Config",
    "ConfigError",
    "NumericsSection",
    "OutputSection",
    "PhaseFieldSection",
    "RunSection",
    "Section",
    "apply_overrides",
    "config_from_mapping",
    "load_config",
    "param",
    "parse_override",
    "read_toml",
    "reference_markdown",
    "require",
]
