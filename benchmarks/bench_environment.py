"""Time the generation of 1000 s of every environment case (issue 4: "well under a second").

Run: ``python benchmarks/bench_environment.py [duration_s] [repeats]``.  Each
case is timed as the best of ``repeats`` calls after a warm-up call (caches of
filter fits and quantile tables filled), and compared with numpy drawing the
same number of white-noise samples in the same run, a baseline that moves with
the machine.  Prints a table; the figures in docs/environment.md come from it.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from pysim.environment import DISTURBANCE_CASES, SCINTILLATION_CASES, disturbance, scintillation


def best_of(fn, repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main(duration_s: float = 1000.0, repeats: int = 5) -> None:
    rows = []
    for case in DISTURBANCE_CASES:
        disturbance(case, 10.0, 0)
        ds = disturbance(case, duration_s, 0)
        samples = ds.sizes["time"] * 3  # three axes of white noise behind them
        rows.append((case, ds.sizes["time"], samples, best_of(lambda: disturbance(case, duration_s, 1), repeats)))
    for case in SCINTILLATION_CASES:
        scintillation(case, 10.0, 0)
        ds = scintillation(case, duration_s, 0)
        samples = ds.sizes["time"] * ds.attrs["n_beams"] * 2  # two gamma factors per beam
        rows.append((case, ds.sizes["time"], samples, best_of(lambda: scintillation(case, duration_s, 1), repeats)))
    rng = np.random.default_rng(0)
    print(f"{duration_s:g} s of each case, best of {repeats}")
    print(f"{'case':24s} {'samples':>9s} {'time s':>8s} {'white noise s':>14s} {'ratio':>6s}")
    for case, n, white, elapsed in rows:
        base = best_of(lambda: rng.standard_normal(white), repeats)
        print(f"{case:24s} {n:9d} {elapsed:8.3f} {base:14.4f} {elapsed / base:6.1f}")


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:2]), *(int(a) for a in sys.argv[2:3]))
