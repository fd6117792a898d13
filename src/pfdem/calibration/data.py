"""Measured indentation data: a CSV of (pressure, rate) points, validated before any compute.

Columns (header required): ``pressure_pa`` [Pa] and ``rate_m_per_s`` [m/s]; other columns are
ignored. Every value must be a finite number > 0; at least :data:`MIN_POINTS` rows at
:data:`MIN_PRESSURES` distinct pressures. Pressures all below :data:`PA_FLOOR` are taken for
MPa (or bar) given where pascals are expected and refused.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from pfdem.config import ConfigError
from pfdem.config.loading import read_text_file

PRESSURE_COLUMN = "pressure_pa"
RATE_COLUMN = "rate_m_per_s"
MIN_POINTS = 3
"""Fewest data points: the power fit y = aP^b has two parameters and the envelopes a third."""
MIN_PRESSURES = 2
"""Fewest distinct pressures: a slope b needs two."""
PA_FLOOR = 1e4
"""If every pressure is below 10 kPa the column is in MPa (or bar), not Pa: pressure
solution experiments load grains at MPa to GPa."""


@dataclass(frozen=True)
class RateData:
    """Measured indentation rates [m/s] at applied pressures [Pa]."""

    pressure_pa: NDArray[np.float64]
    rate_m_per_s: NDArray[np.float64]
    source: str


def read_rate_csv(path: str | Path) -> RateData:
    """Read and validate a measured-rate CSV (clear errors name the row and the column)."""
    path = Path(path)
    text = read_text_file(
        path,
        "calibration data",
        "CSV",
        f"the data must be a CSV text file with columns {PRESSURE_COLUMN}, {RATE_COLUMN}",
        encoding="utf-8-sig",
    )
    with io.StringIO(text, newline="") as fh:
        reader = csv.DictReader(fh)
        columns = reader.fieldnames or []
        missing = [c for c in (PRESSURE_COLUMN, RATE_COLUMN) if c not in columns]
        if missing:
            raise ConfigError(
                f"{path}: missing column(s) {', '.join(missing)}; need {PRESSURE_COLUMN} [Pa] "
                f"and {RATE_COLUMN} [m/s], found {', '.join(columns) or 'no header'}"
            )
        pressures, rates = [], []
        for line, row in enumerate(reader, start=2):
            values = []
            for column in (PRESSURE_COLUMN, RATE_COLUMN):
                raw = (row.get(column) or "").strip()
                if raw == "":
                    raise ConfigError(f"{path}:{line}: {column} is missing")
                try:
                    value = float(raw)
                except ValueError:
                    raise ConfigError(
                        f"{path}:{line}: {column} = {raw!r} is not a number"
                    ) from None
                if not math.isfinite(value) or value <= 0:
                    raise ConfigError(
                        f"{path}:{line}: {column} = {raw} is out of range: allowed finite > 0"
                    )
                values.append(value)
            pressures.append(values[0])
            rates.append(values[1])
    if len(pressures) < MIN_POINTS:
        raise ConfigError(
            f"{path}: {len(pressures)} data point(s); need at least {MIN_POINTS} to fit"
        )
    distinct = sorted(set(pressures))
    if len(distinct) < MIN_PRESSURES:
        raise ConfigError(
            f"{path}: every point is at {PRESSURE_COLUMN} = {distinct[0]:g}; need at least "
            f"{MIN_PRESSURES} distinct pressures to fit the pressure dependence"
        )
    if max(pressures) < PA_FLOOR:
        raise ConfigError(
            f"{path}: {PRESSURE_COLUMN} spans {min(pressures):g} .. {max(pressures):g}: these "
            f"look like MPa, not Pa (allowed: pascals, at least one >= {PA_FLOOR:g} Pa); if "
            f"they are MPa write {min(pressures) * 1e6:g} .. {max(pressures) * 1e6:g}"
        )
    return RateData(np.array(pressures), np.array(rates), str(path))
