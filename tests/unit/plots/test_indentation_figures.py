"""Indentation figures: the solute map is masked in the solid and the indenter (κ_c = 0
blank, said in the titles); every line and shaded band of the saturation plot is in its legend."""

from __future__ import annotations

import numpy as np

import pfdem.plots.indentation as figures
from pfdem.io.run_data import RunRecord, Snapshot


def _record() -> RunRecord:
    r, z = np.arange(10) * 1e-6, np.arange(12) * 1e-6
    eta = np.zeros((1, 10, 12))
    eta[0, :, :5] = 1.0  # solid at low z
    kappa = np.full((10, 12), 1e-12)
    kappa[:, :5] = 0.0  # no transport in the solid
    kappa[:4, 9:] = 0.0  # the indenter
    fields = {"eta": eta, "c": np.full((10, 12), 800.0), "a_s": np.ones((10, 12)), "kappa_c": kappa}
    snapshot = Snapshot(86400.0, {"r_m": r, "z_m": z}, fields, {})
    t = np.linspace(0.0, 86400.0, 5)
    series = {
        "time_s": t,
        "displacement_m": 1e-12 * t,
        "sat_film": np.full(5, 0.85),
        "sat_well": np.full(5, 0.3),
    }
    summary = {"sat_film_mean": 0.85, "sat_well_mean": 0.3, "regime": "diffusion"}
    return RunRecord("indentation", summary, series, snapshot, snapshot)


def _drawn(monkeypatch, draw, tmp_path):
    kept = []
    monkeypatch.setattr(figures, "save", lambda fig, path: kept.append(fig) or path)
    draw(_record(), tmp_path)
    return kept[0]


def test_solute_is_masked_where_there_is_no_fluid(monkeypatch, tmp_path):
    fig = _drawn(monkeypatch, figures._fields, tmp_path)
    axes = fig.axes[:4]  # the maps (their colour bars come after)
    solute = axes[1].collections[0].get_array()
    shown = np.isfinite(np.ma.filled(solute.astype(float), np.nan)).reshape(12, 10).T
    record = _record()
    fluid = (record.last_snapshot.fields["eta"][0] <= 0.5) & (
        record.last_snapshot.fields["kappa_c"] > 0
    )
    assert np.array_equal(shown, fluid)
    assert "grey: solid" in axes[1].get_title() and "κ_c = 0" in axes[3].get_title()


def test_every_line_and_band_of_the_saturation_plot_is_in_its_legend(monkeypatch, tmp_path):
    ax = _drawn(monkeypatch, figures._saturation, tmp_path).axes[0]
    labels = {text.get_text() for text in ax.get_legend().get_texts()}
    drawn = [a.get_label() for a in [*ax.lines, *ax.patches]]
    assert drawn and all(label in labels for label in drawn)
    assert any("diffusion-limited" in label for label in labels)


def test_the_log_bar_labels_powers_of_ten_in_plain_text(monkeypatch, tmp_path):
    record = _record()
    record.last_snapshot.fields["kappa_c"][5:, 5:] = 3e-11  # two decades of κ_c
    fig = _drawn(monkeypatch, figures._fields, tmp_path)
    bar_axis = fig.axes[-1].yaxis  # its labels are made for the current locations
    labels = [t.get_text() for t in bar_axis.get_majorticklabels() if t.get_text()]
    assert labels and all(label.startswith("10") and "$" not in label for label in labels)
    assert "10⁻¹²" in labels


def test_plain_power_rewrites_only_mathtext_powers_of_ten():
    from pfdem.plots.ticks import plain_power

    assert plain_power(r"$\mathdefault{10^{-12}}$") == "10⁻¹²"
    assert plain_power(r"$\mathdefault{10^{3}}$") == "10³"
    assert plain_power(r"$\mathdefault{2\times10^{-12}}$") == r"$\mathdefault{2\times10^{-12}}$"
    assert plain_power("0.5") == "0.5"
