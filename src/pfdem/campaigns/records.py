"""The campaign folder's records: layout, case status files, ``campaign.json`` and ``.csv``.

Folder layout of a campaign ``OUT``::

    OUT/campaign.json          the spec and the case plan (what ``pfdem plot`` reads)
    OUT/campaign.csv           one row per case: parameters, status, summary values, wall time
    OUT/status/<case>.json     each case's record, rewritten atomically at every change
    OUT/cases/<case>/          each case's own run folder (written by the case function)
    OUT/fits.json              fits and simulated-vs-theory (:mod:`pfdem.campaigns.analyze`)
    OUT/figures/               campaign figures (:mod:`pfdem.campaigns.figures`)

Only the parent process of a campaign writes these records; everything that reads a campaign
folder after the fact (analysis, figures, ``pfdem plot``) reads them through this module.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import IO, Any

from pfdem.campaigns.spec import CampaignSpec, Case, get_key
from pfdem.io.atomic import write_json, write_with

STATUS_DIR = "status"
CASES_DIR = "cases"


def now_iso() -> str:
    """The current UTC time, ISO 8601 to the second (the records' time stamps)."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def status_path(out_dir: Path, case: Case) -> Path:
    """``OUT/status/<case folder>.json``."""
    return out_dir / STATUS_DIR / f"{case.folder_name}.json"


def read_status(path: Path) -> dict[str, Any] | None:
    """A case's status record, or None if absent or unreadable (then the case re-runs)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def recorded_keys(spec: CampaignSpec) -> list[str]:
    """Config keys whose resolved values each record keeps: the axes, then theory factors."""
    keys = list(spec.axes)
    if spec.theory is not None:
        keys += [k for k in spec.theory.factors if not k.startswith("summary.") and k not in keys]
    return keys


def recorded_parameters(resolved: Mapping[str, Any], keys: list[str]) -> dict[str, Any]:
    """``{key: resolved value}`` for each recorded key (None where the config lacks it)."""
    out: dict[str, Any] = {}
    for key in keys:
        try:
            out[key] = get_key(resolved, key)
        except (KeyError, TypeError):
            out[key] = None
    return out


def write_campaign_json(out_dir: Path, spec: CampaignSpec, cases: list[Case]) -> None:
    """``campaign.json``: the spec, the pfdem version and the case plan."""
    from pfdem import __version__

    data = spec.to_dict()
    data["pfdem_version"] = __version__
    data["written"] = now_iso()
    data["cases"] = [
        {"name": c.name, "folder": c.folder_name, "values": c.values, "axes": list(c.axes)}
        for c in cases
    ]
    write_json(out_dir / "campaign.json", data)


def _scalar(value: Any) -> bool:
    return isinstance(value, bool | int | float | str)


def _csv_rows(records: list[dict[str, Any]], keys: list[str]) -> Iterator[dict[str, Any]]:
    for r in records:
        row: dict[str, Any] = {"case": r["name"], "status": r["status"]}
        for k in keys:
            row[k] = r.get("parameters", {}).get(k)
        row["wall_time_s"] = r.get("wall_time_s")
        row["attempts"] = r.get("attempts")
        for k, v in r.get("summary", {}).items():
            if k != "status" and _scalar(v):
                row[k] = v
        row["error"] = (r.get("error") or "").splitlines()[0] if r.get("error") else ""
        row["config_hash"] = (r.get("config_hash") or "")[:16]
        row["run_dir"] = r.get("run_dir")
        yield row


def write_campaign_csv(path: Path, records: list[dict[str, Any]], keys: list[str]) -> None:
    """``campaign.csv``: case, status, parameters, wall time, summary values, error."""
    rows = list(_csv_rows(records, keys))
    head = ["case", "status", *keys, "wall_time_s", "attempts"]
    tail = ["error", "config_hash", "run_dir"]
    summary_cols = sorted({k for row in rows for k in row} - set(head) - set(tail))
    columns = [*head, *summary_cols, *tail]

    def writer(fh: IO[str]) -> None:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({k: ("" if row.get(k) is None else row[k]) for k in columns})

    write_with(path, writer)


def load_records(out_dir: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """``campaign.json`` and the case records of a campaign folder, in plan order."""
    out_dir = Path(out_dir)
    campaign = json.loads((out_dir / "campaign.json").read_text(encoding="utf-8"))
    records = []
    for case in campaign["cases"]:
        rec = read_status(out_dir / STATUS_DIR / f"{case['folder']}.json")
        records.append(rec if rec is not None else {**case, "status": "pending", "summary": {}})
    return campaign, records
