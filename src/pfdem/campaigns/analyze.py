"""Fits of a campaign's swept quantity and its simulated-vs-theory check -> ``fits.json``.

Reads only the campaign folder (``campaign.json`` and ``status/``), so it can be redone
without re-running anything. ``fits.json`` holds, per axis, the data points it fitted (so the
figures need nothing else)::

    {"quantity": "front_speed_m_per_s", "mode": "one_at_a_time",
     "axes": {"planar_front.tilt": {"series": [
         {"label": "", "fixed": {}, "cases": [...], "x": [...], "y": [...],
          "fits": {"proportional": {...Fit.to_dict()...}, "power": {"error": "..."}}}]}},
     "theory": {"alpha": ..., "mean_relative_error": ..., "max_relative_error": ...,
                "cases": [...], "axis": [...], "y_sim": [...], "y_theory": [...], ...}}

One-at-a-time campaigns have one series per axis (the default case plus the cases varying
that axis). Grid campaigns have one series per combination of the other axes' values.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pfdem.analysis.fits import fit_model, sim_vs_theory, theory_shape
from pfdem.campaigns.records import load_records
from pfdem.campaigns.spec import DEFAULT_CASE, format_value
from pfdem.io.atomic import write_json


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _series(
    key: str,
    records: list[dict[str, Any]],
    quantity: str,
    models: list[str],
    label: str,
    fixed: Mapping[str, Any],
) -> dict[str, Any]:
    points = []
    for r in records:
        x = r.get("parameters", {}).get(key)
        y = _number(r.get("summary", {}).get(quantity))
        if x is not None and y is not None:
            points.append((x, y, r["name"]))
    numeric = all(_number(p[0]) is not None for p in points)
    if numeric:
        points.sort(key=lambda p: float(p[0]))
    out: dict[str, Any] = {
        "label": label,
        "fixed": dict(fixed),
        "cases": [p[2] for p in points],
        "x": [p[0] for p in points],
        "y": [p[1] for p in points],
        "numeric": numeric,
        "fits": {},
    }
    for model in models:
        if not numeric:
            out["fits"][model] = {"error": "axis values are not numbers"}
            continue
        try:
            out["fits"][model] = fit_model(model, out["x"], out["y"]).to_dict()
        except (ValueError, RuntimeError) as exc:
            out["fits"][model] = {"error": str(exc)}
    return out


def analyze(campaign: Mapping[str, Any], records: list[dict[str, Any]]) -> dict[str, Any]:
    """The content of ``fits.json`` from ``campaign.json`` and the case records."""
    quantity = campaign["quantity"]
    axes: list[str] = list(campaign["axes"])
    done = [
        r
        for r in records
        if r.get("status") == "completed"
        and _number(r.get("summary", {}).get(quantity)) is not None
    ]
    result: dict[str, Any] = {
        "quantity": quantity,
        "mode": campaign["mode"],
        "n_cases": len(records),
        "n_used": len(done),
        "not_used": sorted(r["name"] for r in records if r not in done),
        "axes": {},
        "theory": None,
    }
    for key in axes:
        models = list(campaign.get("fits", {}).get(key, []))
        if campaign["mode"] == "grid":
            others = [k for k in axes if k != key]
            groups: dict[str, list[dict[str, Any]]] = {}
            fixed_of: dict[str, dict[str, Any]] = {}
            for r in done:
                fixed = {k: r.get("parameters", {}).get(k) for k in others}
                label = ", ".join(
                    f"{k.rsplit('.', 1)[-1]}={format_value(v)}" for k, v in fixed.items()
                )
                groups.setdefault(label, []).append(r)
                fixed_of[label] = fixed
            series = [
                _series(key, g, quantity, models, lbl, fixed_of[lbl]) for lbl, g in groups.items()
            ]
        else:
            on_axis = [r for r in done if key in r.get("axes", [])]
            series = [_series(key, on_axis, quantity, models, "", {})]
        result["axes"][key] = {"series": series}

    theory = campaign.get("theory")
    if theory and done:
        result["theory"] = _theory(theory, done, quantity, campaign["mode"] == "grid")
    return result


def _theory(
    theory: Mapping[str, Any], done: list[dict[str, Any]], quantity: str, grid: bool
) -> dict[str, Any]:
    factors: dict[str, float] = dict(theory["factors"])
    features: dict[str, list[float]] = {k: [] for k in factors}
    used, missing = [], []
    for r in done:
        values = {}
        for key in factors:
            if key.startswith("summary."):
                v = _number(r.get("summary", {}).get(key.removeprefix("summary.")))
            else:
                v = _number(r.get("parameters", {}).get(key))
            values[key] = v
        if any(v is None for v in values.values()):
            missing.append(r["name"])
            continue
        used.append(r)
        for key, v in values.items():
            features[key].append(float(v))  # type: ignore[arg-type]
    out: dict[str, Any] = {
        "factors": factors,
        "label": theory.get("label", ""),
        "missing_factors": missing,
    }
    if not used:
        out["error"] = "no completed case has every theory factor"
        return out
    y_sim = [float(r["summary"][quantity]) for r in used]
    try:
        comparison = sim_vs_theory(
            y_sim, theory_shape(features, factors), alpha=theory.get("alpha")
        )
    except ValueError as exc:
        out["error"] = str(exc)
        return out
    out.update(comparison.to_dict())
    out["cases"] = [r["name"] for r in used]
    out["axis"] = [
        "grid" if grid else DEFAULT_CASE if len(r.get("axes", [])) != 1 else r["axes"][0]
        for r in used
    ]
    out["y_sim"] = y_sim
    return out


def write_fits(out_dir: str | Path) -> dict[str, Any]:
    """Analyse a campaign folder and write its ``fits.json``; returns what was written."""
    campaign, records = load_records(out_dir)
    result = analyze(campaign, records)
    write_json(Path(out_dir) / "fits.json", result)
    return result
