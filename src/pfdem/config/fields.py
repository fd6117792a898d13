"""Config field declaration, type conversion and range checks; the :class:`Section` base."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar


class ConfigError(ValueError):
    """A configuration value is missing, unknown or outside its allowed range."""


def param(
    default: Any = dataclasses.MISSING,
    *,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Iterable[Any] | None = None,
) -> Any:
    """Declare a config field with its documentation and allowed range."""
    metadata = {
        "doc": doc,
        "gt": gt,
        "ge": ge,
        "lt": lt,
        "le": le,
        "choices": tuple(choices) if choices is not None else None,
    }
    if isinstance(default, list | dict):
        raise TypeError("use a tuple for sequence defaults")
    return field(default=default, metadata=metadata)


def _range_text(meta: Mapping[str, Any]) -> str:
    parts = []
    if meta.get("gt") is not None:
        parts.append(f"> {meta['gt']:g}")
    if meta.get("ge") is not None:
        parts.append(f">= {meta['ge']:g}")
    if meta.get("lt") is not None:
        parts.append(f"< {meta['lt']:g}")
    if meta.get("le") is not None:
        parts.append(f"<= {meta['le']:g}")
    if meta.get("choices") is not None:
        parts.append("one of " + ", ".join(repr(c) for c in meta["choices"]))
    return " and ".join(parts) if parts else "any finite value"


def _resolved_type(cls: type, name: str) -> Any:
    hints = typing.get_type_hints(cls)
    return hints[name]


def _convert(value: Any, target: Any, key: str) -> Any:
    """Convert a TOML/override value to the declared field type."""
    origin = typing.get_origin(target)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(target) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.strip().lower() == "none"):
            return None
        return _convert(value, args[0], key)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        (item_type, *_rest) = typing.get_args(target)
        return tuple(_convert(v, item_type, key) for v in value)
    if target is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    if target is int:
        if isinstance(value, bool):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str):
            try:
                return int(value)
            except ValueError:
                pass
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    if target is float:
        if isinstance(value, bool):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        try:
            converted = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}: expected a number, got {value!r}") from None
        if not math.isfinite(converted):
            raise ConfigError(f"{key}: must be a finite number, got {value!r}")
        return converted
    if target is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config field type {target!r} for {key}")


def _check_range(value: Any, meta: Mapping[str, Any], key: str) -> None:
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        bad = (
            (meta.get("gt") is not None and not v > meta["gt"])
            or (meta.get("ge") is not None and not v >= meta["ge"])
            or (meta.get("lt") is not None and not v < meta["lt"])
            or (meta.get("le") is not None and not v <= meta["le"])
            or (meta.get("choices") is not None and v not in meta["choices"])
        )
        if bad:
            raise ConfigError(f"{key} = {value!r} is out of range: allowed {_range_text(meta)}")


S = TypeVar("S", bound="Section")


@dataclass(frozen=True)
class Section:
    """Base of every config section: typed fields built with :func:`param`."""

    section_name: ClassVar[str] = ""

    @classmethod
    def from_mapping(cls: type[S], data: Mapping[str, Any]) -> S:
        """Build the section from a TOML table, checking keys, types and ranges."""
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - set(fields))
        if unknown:
            raise ConfigError(
                f"unknown key(s) {', '.join(cls.section_name + '.' + u for u in unknown)}; "
                f"valid keys of [{cls.section_name}]: {', '.join(sorted(fields))}"
            )
        kwargs: dict[str, Any] = {}
        for name, f in fields.items():
            key = f"{cls.section_name}.{name}"
            if name in data:
                value = _convert(data[name], _resolved_type(cls, name), key)
            elif f.default is not dataclasses.MISSING:
                value = f.default
            else:
                raise ConfigError(f"missing required key {key}: {f.metadata.get('doc', '')}")
            if value is not None:
                _check_range(value, f.metadata, key)
            kwargs[name] = value
        section = cls(**kwargs)
        section.validate()
        return section

    def validate(self) -> None:
        """Cross-field checks; override in sections that need them."""

    def to_mapping(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out

    @classmethod
    def describe(cls) -> list[tuple[str, str, str, str]]:
        """(key, default, allowed range, doc) rows, for docs and ``--help``."""
        rows = []
        for f in dataclasses.fields(cls):
            default = "required" if f.default is dataclasses.MISSING else repr(f.default)
            kind = _resolved_type(cls, f.name)
            allowed = _range_text(f.metadata)
            if kind in (str, bool) and f.metadata.get("choices") is None:
                allowed = "string" if kind is str else "true or false"
            rows.append((f.name, default, allowed, f.metadata.get("doc", "")))
        return rows


def require(condition: bool, message: str) -> None:
    """Raise :class:`ConfigError` with ``message`` unless ``condition`` holds."""
    if not condition:
        raise ConfigError(message)
