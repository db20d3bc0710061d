"""The paper's Figure 3: a 50 x 50 region with a 1e5 photons/s beacon on the north-west limb of a 4-pixel
Earth (5e4 photons/s per lit pixel), 1e4 photons/s per pixel of background, integrated over 0.01 s, seen by
the up-counter S and by the square-law statistic W = U^2 + V^2.

Contrast figure checked: over the 11 x 11 pixels around the beacon (they hold the whole Earth), the share of
the excess over the image's median level that lies in the beacon's 3 x 3 pixels, f = sum_beacon (X - med X)
/ sum_box (X - med X), and where the centroid of that excess lands. In S the Earth holds most of the excess (f < 0.5, its centroid more than 1 px from the
beacon, on the Earth); in W the beacon holds nearly all of it (f > 0.9, centroid within 0.2 px; about 0.97 and 0.05 px): W separates
the beacon from the Earth, S does not. Run this file as a script to write docs/figure3_S_W.png.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from pysim import _core

det = _core.detector
BEACON = (64.5, 64.5)  # [px] centre of a pixel (x, y); the Earth centre is half a diameter to the south-east
HALF = 25             # 50 x 50 region around the beacon


def figure3_frame(seed: int = 3) -> dict:
    """One 10 ms frame of the whole array for the Figure 3 case; returns the 50 x 50 crops of S and W."""
    p = det.ArrayParams()  # defaults are Figure 3's Earth, background and geometry
    p.seed = seed
    r = det.simulate(p, BEACON[0], BEACON[1], 1e5, steps_per_frame=10, h=1e-3)
    i0 = int(BEACON[1]) - HALF
    j0 = int(BEACON[0]) - HALF
    crop = np.s_[0, i0:i0 + 2 * HALF, j0:j0 + 2 * HALF]
    U, V, S = r["U"][crop], r["V"][crop], r["S"][crop]
    earth = det.earth_coverage(p, BEACON[0] + p.earth_offset_x, BEACON[1] + p.earth_offset_y)[i0:i0 + 2 * HALF, j0:j0 + 2 * HALF]
    return {"S": S, "W": U ** 2 + V ** 2, "origin": (j0, i0), "earth": earth, "beacon": (BEACON[0] - j0, BEACON[1] - i0)}


def contrast(X: np.ndarray, beacon: tuple[float, float], box: int = 5) -> tuple[float, float]:
    """(f, d): the beacon's 3 x 3 share of the excess over the image's median, and the distance [px] from
    the beacon to the centroid of that excess, both over the (2 box + 1)^2 pixels around the beacon (which
    hold the whole Earth; farther out only background noise would enter, at long lever arms)."""
    bi, bj = int(beacon[1]), int(beacon[0])
    win = np.s_[bi - box:bi + box + 1, bj - box:bj + box + 1]
    e = (X - np.median(X))[win]
    f = e[box - 1:box + 2, box - 1:box + 2].sum() / e.sum()
    rows, cols = np.indices(e.shape)
    cx = (e * (cols + bj - box + 0.5)).sum() / e.sum()
    cy = (e * (rows + bi - box + 0.5)).sum() / e.sum()
    return float(f), float(np.hypot(cx - beacon[0], cy - beacon[1]))


def save_figure(path: Path, seed: int = 3) -> None:
    """Writes the two panels (S and W) as one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fr = figure3_frame(seed)
    j0, i0 = fr["origin"]
    extent = (j0, j0 + 2 * HALF, i0 + 2 * HALF, i0)  # pixel edges; rows grow downwards (north up)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8))
    for ax, key, title in ((axes[0], "S", "up-counter S [counts]"), (axes[1], "W", "W = U$^2$ + V$^2$ [counts$^2$]")):
        im = ax.imshow(fr[key], extent=extent, cmap="viridis", interpolation="nearest")
        fig.colorbar(im, ax=ax, shrink=0.85)
        f, d = contrast(fr[key], fr["beacon"])
        ax.set_title(f"{title}\nbeacon share of excess {f:.2f}, excess centroid {d:.2f} px from beacon", fontsize=9)
        ax.set_xlabel("column x [px]")
        ax.set_ylabel("row y [px]")
        ax.contour(np.arange(j0, j0 + 2 * HALF) + 0.5, np.arange(i0, i0 + 2 * HALF) + 0.5, fr["earth"], levels=[0.5],
                   colors="w", linewidths=0.6)
    fig.suptitle("Figure 3 case: 1e5 photons/s beacon on the NW limb of a 4 px Earth (5e4 photons/s/px), "
                 "background 1e4 photons/s/px, 0.01 s (white: Earth limb)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def test_w_separates_the_beacon_from_the_earth_where_s_does_not():
    for seed in (3, 4, 5):
        fr = figure3_frame(seed)
        fS, dS = contrast(fr["S"], fr["beacon"])
        fW, dW = contrast(fr["W"], fr["beacon"])
        assert fS < 0.5 and dS > 1.0, (seed, fS, dS)
        assert fW > 0.9 and dW < 0.2, (seed, fW, dW)
        # In S the Earth is as bright as the beacon's pixel within a factor 3; in W it is buried.
        earth_only = fr["earth"] > 0.99
        bi, bj = int(fr["beacon"][1]), int(fr["beacon"][0])
        earth_only[bi - 1:bi + 2, bj - 1:bj + 2] = False
        assert fr["S"][earth_only].max() > fr["S"][bi, bj] / 3
        assert fr["W"][earth_only].max() < fr["W"][bi, bj] / 100


def test_figure_is_written(tmp_path):
    out = tmp_path / "figure3.png"
    save_figure(out)
    assert out.stat().st_size > 10_000


if __name__ == "__main__":
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[2] / "docs" / "figure3_S_W.png"
    save_figure(target)
    print(f"wrote {target}")
