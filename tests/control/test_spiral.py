"""Spiral search path (paper eqs 26-29): path speed, loop separation, and agreement with eq. 29 integrated
numerically."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pysim.control.spiral import Spiral


@pytest.mark.parametrize("speed,sep", [(30.0, 8.0), (10.0, 4.0), (80.0, 12.0)])
def test_theta_matches_eq29_integrated(speed, sep):
    dt = 0.01
    sp = Spiral(speed, sep, dt)
    n = 2000
    th = np.array([sp.step() and sp.theta for _ in range(n)])
    t = (np.arange(n) + 1) * dt
    sol = solve_ivp(lambda _t, y: [2 * math.pi * speed / sep / math.sqrt(1 + y[0] ** 2)], (0, t[-1]), [0.0],
                    t_eval=t, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(th, sol.y[0], rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize("speed,sep", [(30.0, 8.0), (10.0, 4.0)])
def test_path_speed_is_s_max(speed, sep):
    """Chord speed between samples equals s_max to within the chord-arc difference (kappa ds)^2 / 24."""
    dt = 0.01
    sp = Spiral(speed, sep, dt)
    p = np.array([sp.step() for _ in range(5000)])
    ds = speed * dt
    chord = np.hypot(*np.diff(p, axis=0).T)
    r = np.hypot(p[1:, 0], p[1:, 1])
    # Curvature of an Archimedean spiral is below 2 / r; keep r > 2 ds so the bound is meaningful.
    ok = r > 5 * ds
    bound = (2.0 / r[ok] * ds) ** 2 / 24 * ds
    assert np.all(np.abs(chord[ok] - ds) <= bound + 1e-12)
    assert np.all(chord <= ds * (1 + 1e-12))  # a chord is never longer than its arc


def test_loop_separation_is_g():
    """Radius grows by exactly g per turn: successive crossings of the +x axis are g apart (eq. 28)."""
    g = 8.0
    sp = Spiral(30.0, g, 0.001)
    pts = np.array([sp.step() for _ in range(60000)])
    x, y = pts[:, 0], pts[:, 1]
    idx = np.nonzero((y[:-1] < 0) & (y[1:] >= 0) & (x[1:] > 0))[0]
    # Interpolate the crossing radius.
    t = -y[idx] / (y[idx + 1] - y[idx])
    xc = x[idx] + t * (x[idx + 1] - x[idx])
    assert len(xc) >= 5
    np.testing.assert_allclose(np.diff(xc), g, rtol=1e-5)


def test_repeatable_and_reset():
    a = Spiral(30.0, 8.0, 0.01)
    pa = [a.step() for _ in range(500)]
    a.reset()
    pb = [a.step() for _ in range(500)]
    assert pa == pb  # bit for bit


@pytest.mark.parametrize("bad", [dict(speed=0.0), dict(separation=-1.0), dict(dt=float("nan"))])
def test_bad_parameters(bad):
    kw = dict(speed=30.0, separation=8.0, dt=0.01)
    kw.update(bad)
    with pytest.raises(ValueError, match=list(bad)[0]):
        Spiral(**kw)
