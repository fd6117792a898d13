"""A whole run configuration (:class:`Config`): loading from TOML or mappings, overrides."""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from pfdem.config.fields import ConfigError, Section
from pfdem.config.registry import scenario_names, scenario_section
from pfdem.config.sections import (
    COMMON_SECTIONS,
    ChemistrySection,
    NumericsSection,
    OutputSection,
    PhaseFieldSection,
    RunSection,
)


@dataclass(frozen=True)
class Config:
    """A resolved run configuration."""

    run: RunSection
    phase_field: PhaseFieldSection
    chemistry: ChemistrySection
    numerics: NumericsSection
    output: OutputSection
    scenario: Section

    def to_mapping(self) -> dict[str, Any]:
        out = {
            s.section_name: s.to_mapping()
            for s in (self.run, self.phase_field, self.chemistry, self.numerics, self.output)
        }
        out[self.scenario.section_name] = self.scenario.to_mapping()
        return out

    def to_toml(self) -> str:
        return tomli_w.dumps(self.to_mapping())

    def replace(self, overrides: Iterable[str]) -> Config:
        """A new config with ``section.key=value`` overrides applied and re-validated."""
        return config_from_mapping(apply_overrides(self.to_mapping(), overrides))


def _scenario_section(name: str) -> type[Section]:
    try:
        return scenario_section(name)
    except KeyError:
        raise ConfigError(
            f"run.scenario = {name!r} is not a scenario; valid: {', '.join(scenario_names())}"
        ) from None


def config_from_mapping(data: Mapping[str, Any]) -> Config:
    """Validate a nested mapping (as read from TOML) into a :class:`Config`."""
    for name, table in data.items():
        if not isinstance(table, Mapping):
            raise ConfigError(
                f"{name} = {table!r}: every top-level entry must be a table [{name}] of keys"
            )
    if "run" not in data or "scenario" not in data["run"]:
        raise ConfigError("missing required key run.scenario")
    scenario_cls = _scenario_section(str(data["run"]["scenario"]))
    valid = {s.section_name for s in COMMON_SECTIONS} | {scenario_cls.section_name}
    unknown = sorted(set(data) - valid)
    if unknown:
        raise ConfigError(
            f"unknown section(s) {', '.join('[' + u + ']' for u in unknown)}; "
            f"valid sections: {', '.join(sorted(valid))}"
        )
    sections = {
        s.section_name: s.from_mapping(data.get(s.section_name, {})) for s in COMMON_SECTIONS
    }
    scenario = scenario_cls.from_mapping(data.get(scenario_cls.section_name, {}))
    config = Config(scenario=scenario, **sections)  # type: ignore[arg-type]
    validate_across = getattr(scenario, "validate_with", None)
    if callable(validate_across):
        validate_across(config)
    return config


def parse_override(text: str) -> tuple[str, str, Any]:
    """Split ``section.key=value`` into its parts, parsing the value as TOML if possible."""
    if "=" not in text or "." not in text.split("=", 1)[0]:
        raise ConfigError(f"override {text!r} must look like section.key=value")
    path, raw = text.split("=", 1)
    section, key = path.strip().split(".", 1)
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return section, key, value


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Return a deep copy of ``data`` with the overrides applied."""
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for text in overrides:
        section, key, value = parse_override(text)
        out.setdefault(section, {})[key] = value
    return out


def read_toml(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} does not exist")
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def load_config(
    source: str | Path | Mapping[str, Any] | Config, overrides: Iterable[str] = ()
) -> Config:
    """Load a config from a TOML path, a mapping or an existing Config, with overrides."""
    if isinstance(source, Config):
        return source.replace(overrides) if overrides else source
    data = dict(source) if isinstance(source, Mapping) else read_toml(source)
    return config_from_mapping(apply_overrides(data, overrides))
