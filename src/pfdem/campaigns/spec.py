"""Campaign TOML -> :class:`CampaignSpec` -> list of :class:`Case`.

A campaign names a base run config and the axes swept around it::

    [campaign]
    name = "front_speed_vs_tilt"
    base = "../examples/planar_front.toml"   # relative to this file
    mode = "one_at_a_time"                   # or "grid"
    quantity = "front_speed_m_per_s"         # summary.json key that is fitted and plotted
    overrides = ["run.end_time_s=2000"]      # applied to every case (optional)

    [axes]                                   # config key -> values
    "planar_front.tilt" = [0.05, 0.1, 0.15, 0.2]

    [fits]                                   # optional; default: all three models per axis
    "planar_front.tilt" = ["proportional", "linear", "power"]

    [theory]                                 # optional: simulated vs theory (paper §2.3)
    factors = { "planar_front.tilt" = 1.0, "summary.some_key" = 1.0 }
    alpha = "mean"                           # or a number
    label = "$e_d$"

    [labels]                                 # optional axis labels for figures
    "planar_front.tilt" = "tilt $e_d$ [-]"

    [cluster]                                # optional: a batch cluster (cluster_options.py)
    scheduler = "slurm"

``one_at_a_time`` varies one axis at a time around the base config (the paper's Tables 2-4:
the bold default plus the explored values); the base itself is the case ``default`` and
belongs to every axis. ``grid`` runs the full Cartesian product. Case names are readable:
``tilt=0.1``, or ``tilt=0.1,width_cells=32`` on a grid (the last part of the key, the full key
where two axes share it).

The theory is a product of powers -- no expressions are evaluated. A factor's key is a config
key (``section.key``, read from the case's resolved config) or ``summary.<key>`` (read from the
case's summary).
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pfdem.campaigns.cluster_options import check_cluster_table
from pfdem.campaigns.errors import CampaignError
from pfdem.config import ConfigError, read_toml

__all__ = ["CampaignError", "CampaignSpec", "Case", "build_cases", "load_campaign"]

MODES = ("one_at_a_time", "grid")
FIT_MODELS = ("proportional", "linear", "power")  # as pfdem.analysis.fits.FIT_MODELS
DEFAULT_CASE = "default"

Resolver = Callable[[Mapping[str, Any]], dict[str, Any]]


@dataclass(frozen=True)
class TheorySpec:
    """``y_theory = α Π value(key)^exponent`` (see module docstring)."""

    factors: dict[str, float]
    alpha: float | None = None  # None: α from the mean (paper §2.3)
    label: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"factors": dict(self.factors), "alpha": self.alpha, "label": self.label}


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed campaign file.

    Attributes
    ----------
    name : campaign name (default output folder ``runs/<name>``)
    base : base run config (nested mapping, as read from its TOML, not yet validated)
    mode : ``"one_at_a_time"`` or ``"grid"``
    quantity : summary key that is fitted and plotted
    axes : config key -> swept values, in file order
    overrides : ``section.key=value`` strings applied to the base for every case
    fits : config key -> fit models to apply along that axis
    theory : optional simulated-vs-theory definition
    labels : config or summary key -> figure axis label
    cluster : the checked ``[cluster]`` table (:mod:`pfdem.campaigns.cluster_options`)
    source : the campaign file, when read from one
    """

    name: str
    base: dict[str, Any]
    mode: str
    quantity: str
    axes: dict[str, tuple[Any, ...]]
    overrides: tuple[str, ...] = ()
    fits: dict[str, tuple[str, ...]] = field(default_factory=dict)
    theory: TheorySpec | None = None
    labels: dict[str, str] = field(default_factory=dict)
    cluster: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None

    def with_overrides(self, overrides: Sequence[str]) -> CampaignSpec:
        """A copy with extra overrides applied to every case (the CLI's ``--set``)."""
        return dataclasses.replace(self, overrides=(*self.overrides, *overrides))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form written to ``campaign.json`` (enough for ``pfdem plot``)."""
        return {
            "name": self.name,
            "mode": self.mode,
            "quantity": self.quantity,
            "axes": {k: list(v) for k, v in self.axes.items()},
            "overrides": list(self.overrides),
            "fits": {k: list(v) for k, v in self.fits.items()},
            "theory": self.theory.to_dict() if self.theory else None,
            "labels": dict(self.labels),
            "cluster": {k: list(v) if isinstance(v, tuple) else v for k, v in self.cluster.items()},
            "source": str(self.source) if self.source else None,
            "base": self.base,
        }


@dataclass(frozen=True)
class Case:
    """One run of a campaign.

    Attributes
    ----------
    name : readable, unique name (``tilt=0.1``; ``default`` for the base)
    values : axis key -> value this case sets (empty for ``default``)
    axes : axes along which this case lies (one-at-a-time: its axis, or all for ``default``;
        grid: all)
    config : the case's config mapping before validation (base + overrides + values)
    """

    name: str
    values: dict[str, Any]
    axes: tuple[str, ...]
    config: dict[str, Any]

    @property
    def folder_name(self) -> str:
        """File-system safe version of :attr:`name`."""
        return safe_name(self.name)


def safe_name(name: str) -> str:
    """Replace characters other than letters, digits and ``._=,+-`` with ``_``."""
    return re.sub(r"[^A-Za-z0-9._=,+-]", "_", name)


def config_hash(resolved: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON (sorted keys) of a resolved config mapping."""
    text = json.dumps(resolved, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def resolve_config(mapping: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a config mapping and return it with every default filled in."""
    from pfdem.config import load_config

    return load_config(mapping).to_mapping()


def get_key(mapping: Mapping[str, Any], key: str) -> Any:
    """``mapping[section][name]`` for ``key = "section.name"``; KeyError when absent."""
    section, _, name = key.partition(".")
    return mapping[section][name]


def set_keys(mapping: Mapping[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of a two-level config mapping with ``section.name`` keys set."""
    out = copy.deepcopy(dict(mapping))
    for key, value in values.items():
        section, _, name = key.partition(".")
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise CampaignError(f"{section!r} is not a table of the base config")
        table[name] = value
    return out


def format_value(value: Any) -> str:
    """Short text of an axis value: ``0.1``, ``1e-06``, ``32``, ``true``, ``lu``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list | tuple):
        return "[" + ";".join(format_value(v) for v in value) + "]"
    return str(value)


def _short_names(keys: Sequence[str]) -> dict[str, str]:
    tails = [k.rsplit(".", 1)[-1] for k in keys]
    return {k: (t if tails.count(t) == 1 else k) for k, t in zip(keys, tails, strict=True)}


def load_campaign(path: str | Path) -> CampaignSpec:
    """Read and check a campaign TOML file (see module docstring for the format)."""
    path = Path(path)
    if not path.is_file():
        raise CampaignError(f"campaign file {path} does not exist")
    return campaign_from_mapping(_read_toml(path), root=path.parent, source=path)


def _read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; unreadable, binary or malformed files are a CampaignError."""
    try:
        return read_toml(path)
    except ConfigError as exc:
        raise CampaignError(str(exc)) from None


def campaign_from_mapping(
    data: Mapping[str, Any], *, root: Path | None = None, source: Path | None = None
) -> CampaignSpec:
    """Build a :class:`CampaignSpec` from a parsed campaign TOML.

    ``campaign.base`` is a path (relative to ``root``) to a run config TOML, or an inline table.
    """
    valid_tables = {"campaign", "axes", "fits", "theory", "labels", "cluster"}
    unknown = sorted(set(data) - valid_tables)
    if unknown:
        raise CampaignError(
            f"unknown table(s) {', '.join('[' + u + ']' for u in unknown)}; "
            f"valid: {', '.join(sorted(valid_tables))}"
        )
    for table in valid_tables & set(data):
        if not isinstance(data[table], Mapping):
            raise CampaignError(
                f"{table} = {data[table]!r}: must be a table [{table}] of keys, not a value"
            )
    camp = dict(data.get("campaign", {}))
    valid_keys = {"name", "base", "mode", "quantity", "overrides"}
    extra = sorted(set(camp) - valid_keys)
    if extra:
        raise CampaignError(
            f"unknown key(s) campaign.{', campaign.'.join(extra)}; "
            f"valid: {', '.join(sorted(valid_keys))}"
        )
    for key in ("name", "base", "quantity"):
        if key not in camp:
            raise CampaignError(f"missing required key campaign.{key}")
    name = str(camp["name"])
    if not name or safe_name(name) != name:
        raise CampaignError(f"campaign.name {name!r} must be non-empty letters, digits, ._=,+-")
    mode = str(camp.get("mode", "one_at_a_time"))
    if mode not in MODES:
        raise CampaignError(f"campaign.mode = {mode!r}; valid: {', '.join(MODES)}")

    base_ref = camp["base"]
    if isinstance(base_ref, Mapping):
        base = copy.deepcopy(dict(base_ref))
    else:
        base_path = Path(str(base_ref))
        if not base_path.is_absolute():
            base_path = (root or Path.cwd()) / base_path
        if not base_path.is_file():
            raise CampaignError(f"campaign.base: config file {base_path} does not exist")
        base = _read_toml(base_path)

    overrides = camp.get("overrides", [])
    if not isinstance(overrides, list) or not all(isinstance(o, str) for o in overrides):
        raise CampaignError('campaign.overrides must be a list of "section.key=value" strings')

    raw_axes = data.get("axes", {})
    if not raw_axes:
        raise CampaignError("[axes] must name at least one config key and its values")
    axes: dict[str, tuple[Any, ...]] = {}
    for key, values in raw_axes.items():
        _check_key(key, "axes")
        if not isinstance(values, list) or not values:
            raise CampaignError(f"axes.{key!r} must be a non-empty list of values")
        if len({json.dumps(v, sort_keys=True) for v in values}) != len(values):
            raise CampaignError(f"axes.{key!r} lists a value twice: {values}")
        axes[key] = tuple(values)

    fits: dict[str, tuple[str, ...]] = {}
    raw_fits = data.get("fits")
    if raw_fits is None:
        fits = {k: FIT_MODELS for k in axes}
    else:
        for key, models in raw_fits.items():
            if key not in axes:
                raise CampaignError(f"fits.{key!r} is not an axis; axes: {', '.join(axes)}")
            if isinstance(models, str):
                models = [models]
            bad = [m for m in models if m not in FIT_MODELS]
            if bad:
                raise CampaignError(
                    f"fits.{key!r}: unknown model(s) {bad}; valid: {', '.join(FIT_MODELS)}"
                )
            fits[key] = tuple(models)

    theory = _parse_theory(data.get("theory"))
    labels = {str(k): str(v) for k, v in data.get("labels", {}).items()}
    raw_cluster = data.get("cluster", {})
    if not isinstance(raw_cluster, Mapping):
        raise CampaignError("[cluster] must be a table (see docs/campaigns.md)")
    cluster = check_cluster_table(raw_cluster)
    return CampaignSpec(
        name=name,
        base=base,
        mode=mode,
        quantity=str(camp["quantity"]),
        axes=axes,
        overrides=tuple(overrides),
        fits=fits,
        theory=theory,
        labels=labels,
        cluster=cluster,
        source=source,
    )


def _check_key(key: str, table: str) -> None:
    section, dot, name = key.partition(".")
    if not dot or not section or not name or "." in name:
        raise CampaignError(f"{table}: key {key!r} must look like section.key")


def _parse_theory(raw: Mapping[str, Any] | None) -> TheorySpec | None:
    if raw is None:
        return None
    extra = sorted(set(raw) - {"factors", "alpha", "label"})
    if extra:
        raise CampaignError(f"unknown key(s) in [theory]: {extra}; valid: alpha, factors, label")
    factors = raw.get("factors")
    if not isinstance(factors, Mapping) or not factors:
        raise CampaignError('[theory] needs factors = { "section.key" = exponent, ... }')
    out: dict[str, float] = {}
    for key, exponent in factors.items():
        _check_key(key, "theory.factors")
        if isinstance(exponent, bool) or not isinstance(exponent, int | float):
            raise CampaignError(f"theory.factors.{key!r}: exponent must be a number")
        out[key] = float(exponent)
    alpha_raw = raw.get("alpha", "mean")
    if alpha_raw == "mean":
        alpha = None
    elif isinstance(alpha_raw, int | float) and not isinstance(alpha_raw, bool):
        alpha = float(alpha_raw)
        if not math.isfinite(alpha) or alpha == 0.0:
            raise CampaignError("theory.alpha must be finite and non-zero")
    else:
        raise CampaignError(f'theory.alpha must be "mean" or a number, got {alpha_raw!r}')
    return TheorySpec(factors=out, alpha=alpha, label=str(raw.get("label", "")))


def base_config(spec: CampaignSpec) -> dict[str, Any]:
    """The base mapping with the campaign's overrides applied (not validated)."""
    from pfdem.config import apply_overrides

    return apply_overrides(spec.base, spec.overrides)


def build_cases(spec: CampaignSpec, resolve: Resolver = resolve_config) -> list[Case]:
    """The campaign's cases, in run order.

    One-at-a-time: ``default`` (the base), then per axis each value whose resolved config
    differs from the base's (a listed value equal to the default *is* ``default``). Grid: the
    Cartesian product in file order, the last axis varying fastest.

    ``resolve`` validates a mapping and fills defaults (default: :func:`resolve_config`); it is
    used here only to recognise axis values equal to the base's. It raises for an invalid
    base; an invalid case value is left for the engine to report on that case.
    """
    base = base_config(spec)
    short = _short_names(list(spec.axes))
    keys = tuple(spec.axes)
    cases: list[Case] = []
    if spec.mode == "grid":
        for combo in itertools.product(*spec.axes.values()):
            values = dict(zip(keys, combo, strict=True))
            name = ",".join(f"{short[k]}={format_value(v)}" for k, v in values.items())
            cases.append(Case(name=name, values=values, axes=keys, config=set_keys(base, values)))
        return cases

    resolved_base = resolve(base)
    base_hash = config_hash(resolved_base)
    for key in keys:
        try:
            get_key(resolved_base, key)
        except KeyError:
            raise CampaignError(f"axis {key!r} is not a key of the resolved base config") from None
    cases.append(Case(name=DEFAULT_CASE, values={}, axes=keys, config=base))
    for key, axis_values in spec.axes.items():
        for value in axis_values:
            config = set_keys(base, {key: value})
            try:
                same_as_base = config_hash(resolve(config)) == base_hash
            except Exception:
                same_as_base = False  # reported by the engine when the case is run
            if not same_as_base:
                name = f"{short[key]}={format_value(value)}"
                cases.append(Case(name=name, values={key: value}, axes=(key,), config=config))
    names = [c.folder_name for c in cases]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise CampaignError(f"case names collide: {dupes}; give distinct axis values")
    return cases
