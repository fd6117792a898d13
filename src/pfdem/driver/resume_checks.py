"""What a resume may change: config.toml against the checkpoint, and ``--resume --set``.

A checkpoint stores the configuration it was written with (``run_config``: digest and flat
values). On resume, config.toml must match it except in keys declared safe to change mid-run
(``param(..., resume_safe=True)``: the end time, output intervals); overrides given with the
resume are limited to those keys too. Every accepted change is returned so that meta.json can
record it.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from pfdem.config import Config, ConfigError, override_items


def run_config_record(config: Config) -> dict[str, Any]:
    """What a checkpoint keeps of the configuration: its digest and its flat values."""
    return {"digest": config.digest(), "values": config.flat()}


def differences(before: Mapping[str, Any], after: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``{"section.key": {"from": old, "to": new}}`` for every key whose value differs
    (a key set on one side only shows ``None`` on the other)."""
    changed = {}
    for key in sorted(set(before) | set(after)):
        old, new = before.get(key), after.get(key)
        if old != new:
            changed[key] = {"from": old, "to": new}
    return changed


def _describe(changes: Mapping[str, Mapping[str, Any]]) -> str:
    return "; ".join(f"{k}: {v['from']!r} -> {v['to']!r}" for k, v in changes.items())


def check_against_checkpoint(
    config: Config, record: Mapping[str, Any] | None
) -> dict[str, dict[str, Any]]:
    """Compare config.toml (``config``) with the checkpoint's ``record``.

    Returns the changes in resume-safe keys (accepted); raises :class:`ConfigError` naming
    every other changed key. ``record`` None (a checkpoint from before records) checks nothing.
    """
    if record is None or record.get("digest") == config.digest():
        return {}
    changes = differences(record.get("values", {}), config.flat())
    safe = config.resume_safe_keys()
    unsafe = {k: v for k, v in changes.items() if k not in safe}
    if unsafe:
        raise ConfigError(
            "config.toml differs from the configuration the checkpoint was computed with, in "
            f"keys that may not change mid-run: {_describe(unsafe)}. Restore config.toml, or "
            "start a new run (pfdem run CONFIG --out NEW_DIR). Keys that may change on resume: "
            f"{', '.join(sorted(safe))}"
        )
    return changes


def apply_resume_overrides(
    config: Config, overrides: Iterable[str] | Mapping[str, Any]
) -> tuple[Config, dict[str, dict[str, Any]]]:
    """``config`` with ``overrides`` applied, each of which must name a resume-safe key."""
    items = override_items(overrides)
    if not items:
        return config, {}
    safe = config.resume_safe_keys()
    refused = sorted(f"{s}.{k}" for s, k, _ in items if f"{s}.{k}" not in safe)
    if refused:
        raise ConfigError(
            f"--resume --set may change only keys that are safe mid-run; "
            f"{', '.join(refused)} {'is' if len(refused) == 1 else 'are'} not. Allowed: "
            f"{', '.join(sorted(safe))}. To change anything else start a new run."
        )
    new = config.replace({f"{s}.{k}": v for s, k, v in items})
    return new, differences(config.flat(), new.flat())
