"""Spiral search trajectory in detector space (paper eqs 26-29).

``x = r cos(theta)``, ``y = r sin(theta)``, ``r = g theta / (2 pi)`` and
``theta' = (2 pi s_max / g) / sqrt(1 + theta^2)``: the path speed is exactly ``s_max`` and consecutive
loops are ``g`` apart.  Instead of integrating eq. 29 step by step (which would accumulate error), its
closed-form integral ``(theta sqrt(1 + theta^2) + asinh(theta)) / 2 = (2 pi s_max / g) t`` is solved
for theta by Newton's method at each sample, starting from the previous theta: the same t gives the
same theta, bit for bit.
"""
from __future__ import annotations

import math

__all__ = ["Spiral", "spiral_arc_length"]


def spiral_arc_length(theta: float, separation: float) -> float:
    """Arc length [px] of the spiral of eq. 28 from theta = 0 to ``theta``."""
    return separation / (2.0 * math.pi) * 0.5 * (theta * math.sqrt(1.0 + theta * theta) + math.asinh(theta))


class Spiral:
    """Spiral of eqs 26-29 sampled at a fixed interval.

    Parameters
    ----------
    speed : float
        Path speed ``s_max`` [px/s].
    separation : float
        Loop separation ``g`` [px].
    dt : float
        Sample interval [s] of :meth:`step` (the frame interval).
    """

    def __init__(self, speed: float, separation: float, dt: float):
        for name, v in (("speed", speed), ("separation", separation), ("dt", dt)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"Spiral: {name}={v!r}, expected a finite value > 0")
        self.speed = float(speed)  #: [px/s]
        self.separation = float(separation)  #: [px]
        self.dt = float(dt)  #: [s]
        self.reset()

    def reset(self) -> None:
        """Back to the centre: sample 0, theta = 0."""
        self.n = 0  #: samples taken since reset (time = n dt, counted, never summed)
        self.theta = 0.0  #: [rad]
        self.x = 0.0  #: [px]
        self.y = 0.0  #: [px]

    def theta_at(self, t: float) -> float:
        """Solve eq. 29's integral for theta at time ``t`` [s] (Newton from the current theta)."""
        s = self.speed * t  # arc length travelled at constant path speed
        th = self.theta if self.theta > 0 else math.sqrt(2.0 * s * 2.0 * math.pi / self.separation)
        k = self.separation / (2.0 * math.pi)
        for _ in range(60):
            f = spiral_arc_length(th, self.separation) - s
            d = f / (k * math.sqrt(1.0 + th * th))
            th -= d
            if th < 0.0:
                th = 0.0
            if abs(d) <= 1e-14 * (1.0 + th):
                break
        return th

    def step(self) -> tuple[float, float]:
        """Advance one sample and return the offset ``(x_pcd, y_pcd)`` [px] (eqs 26-27)."""
        self.n += 1
        th = self.theta_at(self.n * self.dt)
        self.theta = th
        r = self.separation * th / (2.0 * math.pi)  # eq. 28
        self.x = r * math.cos(th)  # eq. 26
        self.y = r * math.sin(th)  # eq. 27
        return self.x, self.y
