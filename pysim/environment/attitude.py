"""The attitude history as a Dataset: q_IF2BB, w and dw, mutually consistent (docs/environment.md)."""
from __future__ import annotations

import numpy as np

from . import _rotation

__all__ = ["attitude_dataset"]


def attitude_dataset(t: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, ddtheta: np.ndarray,
                     q_ref: np.ndarray | None = None, **attrs):
    """The attitude Dataset of :func:`pysim.environment.disturbance` (docs/environment.md) from a rotation vector relative to ``q_ref`` and its derivatives.

    ``q_IF2BB = q(theta) (x) q_ref``; with ``q_ref`` fixed, the body rate of BB
    relative to IF is ``J_r(theta) dtheta`` (see ``_rotation``).
    """
    import xarray as xr

    q = _rotation.quat_from_rotvec(theta)
    if q_ref is not None:
        q = _rotation.quat_multiply(q, np.broadcast_to(q_ref, q.shape))
    w, dw = _rotation.rates_from_rotvec(theta, dtheta, ddtheta)
    ds = xr.Dataset(
        {
            "q": (("time", "quat"), q, {"long_name": "attitude q_IF2BB, passive, scalar last", "units": "1"}),
            "w": (("time", "axis"), w, {"long_name": "angular velocity of BB relative to IF, in BB",
                                        "units": "rad/s"}),
            "dw": (("time", "axis"), dw, {"long_name": "angular acceleration of BB relative to IF, in BB",
                                          "units": "rad/s2"}),
            "angle": (("time", "axis"), theta, {"long_name": "rotation vector of BB from the reference attitude "
                                                             "(small-angle components)", "units": "rad"}),
        },
        coords={"time": ("time", t, {"units": "s"}), "quat": ["x", "y", "z", "w"], "axis": ["x", "y", "z"]},
        attrs=attrs,
    )
    return ds
