"""The paper's figures from a synthetic run: files written, and the elements the paper shows are there."""
from __future__ import annotations

import numpy as np
from matplotlib.patches import Rectangle

from pysim.results import plots


def test_figure5a_shows_both_spots_and_the_windows(synthetic_run):
    ds = synthetic_run(n_steps=8000)
    fig = plots.figure5a(ds)
    ax = fig.axes[0]
    rects = [p for p in ax.patches if isinstance(p, Rectangle)]
    # the array outline, 64 mode 1 windows, 2 final mode 3 windows
    assert len(rects) == 1 + 64 + 2
    labels = [line.get_label() for line in ax.get_lines()]
    assert "uplink (receive) spot" in labels and "downlink (transmit) spot" in labels
    # the downlink trace is drawn only while the laser is on
    dn = [line for line in ax.get_lines() if line.get_label().startswith("downlink")][0]
    on = ds["downlink_on"].values.astype(bool)
    assert np.isnan(dn.get_xdata()[~on]).all() and np.isfinite(dn.get_xdata()[on]).all()


def test_figure6b_plots_the_noise_psd_level(synthetic_run):
    ds = synthetic_run(noise_px=0.1, n_steps=30000)
    fig = plots.figure6b(ds, settle_s=1.0)
    lines = fig.axes[0].get_lines()
    # white noise of 0.1 px at 100 Hz: 2 (0.8 urad)^2 / 100 Hz = 0.0128 urad^2/Hz
    levels = [line.get_ydata()[0] for line in lines if "mean" in line.get_label()]
    assert len(levels) == 2
    assert np.allclose(levels, 0.0128, rtol=0.1)


def test_save_figures_writes_four_pngs(synthetic_run, tmp_path):
    ds = synthetic_run(n_steps=8000)
    paths = plots.save_figures(ds, tmp_path)
    assert sorted(p.name for p in paths) == ["figure5a.png", "figure5b.png", "figure6a.png", "figure6b.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_figures_of_a_run_that_never_acquired(synthetic_run, tmp_path):
    ds = synthetic_run(t_mode2=100.0, t_mode3=200.0, n_steps=3000)
    assert len(plots.save_figures(ds, tmp_path)) == 4
