"""A whole run configuration (:class:`Config`): loading from TOML or mappings, overrides."""

from __future__ import annotations

import dataclasses
import hashlib
import json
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

    def replace(self, overrides: Iterable[str] | Mapping[str, Any]) -> Config:
        """A new config with ``section.key=value`` overrides applied and re-validated."""
        return config_from_mapping(apply_overrides(self.to_mapping(), overrides))

    def flat(self) -> dict[str, Any]:
        """Every set value as ``{"section.key": value}`` (sequences as lists)."""
        return flatten(self.to_mapping())

    def digest(self) -> str:
        """SHA-256 of the resolved configuration (canonical JSON of :meth:`to_mapping`)."""
        text = json.dumps(self.to_mapping(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def resume_safe_keys(self) -> frozenset[str]:
        """The ``section.key`` names declared safe to change when the run is resumed."""
        sections = (self.run, self.phase_field, self.chemistry, self.numerics, self.output)
        return frozenset(
            f"{s.section_name}.{f.name}"
            for s in (*sections, self.scenario)
            for f in dataclasses.fields(s)
            if f.metadata.get("resume_safe")
        )


def flatten(data: Mapping[str, Any]) -> dict[str, Any]:
    """``{"section": {"key": v}}`` → ``{"section.key": v}``."""
    return {
        f"{name}.{key}": value
        for name, table in data.items()
        if isinstance(table, Mapping)
        for key, value in table.items()
    }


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
    if not section or not key.strip():
        raise ConfigError(f"override {text!r} must look like section.key=value")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = _number_or_text(raw)
    return section, key.strip(), value


def _number_or_text(raw: str) -> Any:
    """A command-line value that is not TOML: a number written loosely (``.5``, ``5.``,
    ``1e5``), else the text itself (``--set numerics.diffusion_solver=amg``)."""
    try:
        return int(raw)
    except ValueError:
        pass
    try:
        return float(raw)
    except ValueError:
        return raw


def override_items(overrides: Iterable[str] | Mapping[str, Any]) -> list[tuple[str, str, Any]]:
    """(section, key, value) of each override: ``section.key=value`` strings, or a mapping
    ``{"section.key": value}`` whose values are taken as they are (strings still converted)."""
    if isinstance(overrides, str):
        raise ConfigError(f"overrides must be a list of strings or a mapping, got {overrides!r}")
    if not isinstance(overrides, Mapping):
        items = []
        for text in overrides:
            if not isinstance(text, str):
                raise ConfigError(
                    f"override {text!r} must be a string section.key=value (or pass a mapping "
                    '{"section.key": value})'
                )
            items.append(parse_override(text))
        return items
    items = []
    for path, value in overrides.items():
        if not isinstance(path, str) or "." not in path:
            raise ConfigError(f"override key {path!r} must look like section.key")
        section, key = path.strip().split(".", 1)
        items.append((section, key, value))
    return items


def apply_overrides(
    data: Mapping[str, Any], overrides: Iterable[str] | Mapping[str, Any]
) -> dict[str, Any]:
    """Return a deep copy of ``data`` with the overrides applied."""
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in data.items()}
    for section, key, value in override_items(overrides):
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise ConfigError(f"override {section}.{key}: {section} is not a table")
        table[key] = value
    return out


def read_text_file(
    path: str | Path, what: str, kind: str, hint: str, encoding: str = "utf-8"
) -> str:
    """Text of a user's input file; a folder, a missing, unreadable, binary or non-UTF-8 file
    is a ConfigError naming the file (``what`` names it, e.g. "config file"; ``kind`` is the
    expected format, e.g. "TOML"; ``hint`` says what the file must be)."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{what} {path} is a folder, not a {kind} file")
    if not path.is_file():
        raise ConfigError(f"{what} {path} does not exist")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read: {exc.strerror}") from None
    try:
        text = raw.decode(encoding)
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte {exc.start} is {raw[exc.start : exc.start + 1]!r}); "
            f"{hint}"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"{path}: binary data (NUL bytes); {hint}")
    return text


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable, binary or malformed file is a ConfigError."""
    text = read_text_file(path, "config file", "TOML", "a config is a TOML text file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def load_config(
    source: str | Path | Mapping[str, Any] | Config,
    overrides: Iterable[str] | Mapping[str, Any] = (),
) -> Config:
    """Load a config from a TOML path, a mapping or an existing Config, with overrides.

    ``overrides`` is a list of ``"section.key=value"`` strings (values parsed as TOML) or a
    mapping ``{"section.key": value}``.
    """
    if isinstance(source, Config):
        return source.replace(overrides) if overrides else source
    data = dict(source) if isinstance(source, Mapping) else read_toml(source)
    return config_from_mapping(apply_overrides(data, overrides))
