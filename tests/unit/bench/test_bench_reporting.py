"""``pfdem bench``: every line has baseline and ratio; a missed target is exit status 1."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pfdem.bench as bench
from pfdem.bench.diffusion_solve import packing_map
from pfdem.bench.phasefield import allen_cahn_benchmark
from pfdem.cli import main


def _fake(passed):
    def run(quick: bool = False) -> dict:
        return {
            "value": 2.0,
            "unit": "ms",
            "baseline": 1.0,
            "baseline_is": "a floor",
            "ratio": 2.0,
            "target": 1.5,
            "passed": passed,
        }

    return run


@pytest.mark.parametrize(("passed", "code"), [(True, 0), (False, 1), (None, 0)])
def test_exit_status_follows_the_targets(monkeypatch, capsys, passed, code):
    monkeypatch.setattr(bench, "_BENCHMARKS", {"fake": "x:y"})
    monkeypatch.setattr(bench, "_load", lambda name: _fake(passed))
    assert main(["bench", "--only", "fake"]) == code
    first = capsys.readouterr().out.splitlines()[0]
    verdict = {True: "PASS", False: "FAIL", None: "-"}[passed]
    assert first == f"fake: 2 ms | baseline 1 (a floor) | ratio 2 (target 1.5) | {verdict}"


def test_allen_cahn_benchmark_reports_its_floor():
    result = allen_cahn_benchmark(quick=True)
    json.dumps(result)
    for key in ("value", "baseline", "ratio", "target", "passed"):
        assert key in result
    assert result["ratio"] == pytest.approx(result["value"] / result["baseline"])
    # the floor is the larger of the memory-traffic and the arithmetic bound (a roofline)
    memory, arithmetic = result["memory_floor_ms"], result["arithmetic_floor_ms"]
    assert result["baseline"] == max(memory, arithmetic)
    assert result["floor_bound_by"] == ("arithmetic" if arithmetic > memory else "memory")
    assert result["ratio_to_memory_floor"] == pytest.approx(result["value"] / memory)


def test_packing_map_is_grain_dominated_with_a_connected_pore():
    from scipy import ndimage

    diffusivity = packing_map(128)
    assert 0.6 < float(np.mean(diffusivity == 0.0)) < 0.8
    _labels, count = ndimage.label(diffusivity > 0)
    assert count == 1
