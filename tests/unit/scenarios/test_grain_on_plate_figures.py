"""The five §3 campaign figures from grain-on-plate run folders."""

from __future__ import annotations

import xarray as xr

import pfdem
from pfdem.plots.grain_on_plate_campaign import draw_campaign, load_cases, snapshot_at_strain

SHORT = [
    "run.end_time_s=86400",
    "output.figures=false",
    "output.vtk=false",
    "output.progress=false",
    "output.snapshot_interval_s=21600",
]


def test_campaign_figures_from_two_runs(examples_dir, tmp_path):
    records = []
    for k_prec in (0.0025, 0.04):
        out = tmp_path / f"k{k_prec}"
        pfdem.run(examples_dir / "grain_on_plate.toml", out, [*SHORT, f"chemistry.k_prec={k_prec}"])
        records.append({"status": "completed", "run_dir": str(out)})
    records.append({"status": "failed", "run_dir": None})
    cases = load_cases(records)
    assert [c.ratio for c in cases] == [0.5, 8.0]
    assert cases[0].group == "connected, pore ×100, harmonic"
    # the snapshot nearest a strain is the one whose interpolated strain is closest
    final = float(cases[1].series["strain"][-1])
    chosen = snapshot_at_strain(cases[1], final)
    with xr.open_dataset(chosen) as ds:
        assert ds.attrs["time_s"] == 86400.0
    written = draw_campaign(tmp_path, records)
    names = sorted(p.name for p in written)
    assert names == [
        "gop_activity_vs_strain.png",
        "gop_exponent_vs_ratio.png",
        "gop_grain_shapes.png",
        "gop_pore_concentration.png",
        "gop_strain_vs_time.png",
    ]
    assert all(p.stat().st_size > 10_000 for p in written)


def test_grain_on_plate_campaigns_plan_valid_cases():
    from pathlib import Path

    from pfdem.campaigns.spec import build_cases, load_campaign

    root = Path(__file__).resolve().parents[3] / "campaigns"
    expected = {
        "grain_on_plate_precipitation.toml": 8,
        "grain_on_plate_regimes.toml": 48,
        "grain_on_plate_convergence_r40.toml": 3,
        "grain_on_plate_convergence_r80.toml": 2,
        "grain_on_plate_convergence_coupling.toml": 3,
        "grain_on_plate_discretisation.toml": 16,
    }
    for name, count in expected.items():
        cases = build_cases(load_campaign(root / name))  # validates every case's config
        assert len(cases) == count, name


def test_campaign_figures_draw_a_categorical_axis(tmp_path):
    import json

    from pfdem.campaigns.figures import draw_campaign_figures

    (tmp_path / "campaign.json").write_text(json.dumps({"cases": [], "labels": {}}))
    series = {"label": "", "fixed": {}, "cases": ["a", "b"], "fits": {}}
    fits = {
        "quantity": "spiers_n",
        "axes": {
            "grain_on_plate.diffusivity_map": {
                "series": [
                    {**series, "x": ["connected", "authors"], "y": [0.3, 0.5], "numeric": False}
                ]
            },
            "chemistry.k_prec": {
                "series": [{**series, "x": [0.0025, 0.08], "y": [0.3, 0.7], "numeric": True}]
            },
        },
    }
    (tmp_path / "fits.json").write_text(json.dumps(fits))
    written = draw_campaign_figures(tmp_path)
    assert sorted(p.name for p in written if p.suffix == ".png") == [
        "spiers_n_vs_diffusivity_map.png",
        "spiers_n_vs_k_prec.png",
    ]
