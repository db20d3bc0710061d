"""Configuration of the controllers and the mode commander: dataclasses, ranges and validation.

Every field carries its unit, its documented range and its source in the field metadata; the same
metadata drives :func:`validate` and :func:`config_from_dict`, so what the docs say is what is checked.
Sources: "paper" = shared/reference/paper-optical-comm-simulation.txt (section and equation given);
"design" = a design choice of this package (docs/control.md explains it); "assumption" = a plant
number the paper does not give, to be replaced by the plant library's value (``pysim._core``) when it
exposes it.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

from ..environment.disturbance import CASES as _DISTURBANCE_CASES  # the estimator's basebody models

__all__ = [
    "CommanderConfig",
    "ControlConfig",
    "DownlinkLoopConfig",
    "EstimatorConfig",
    "GimbalLoopConfig",
    "LocalLoopConfig",
    "PlantModelConfig",
    "ProfileConfig",
    "SpiralConfig",
    "UplinkLoopConfig",
    "config_from_dict",
    "describe",
    "validate",
]

K_OS = 1.0 / 8e-6  # [px/rad] optical sensitivity, paper eq. 8

#: Uplink estimators (docs/estimation.md): none (the raw centroid, the paper's loop), a Kalman filter, or
#: the multiple-model adaptive estimator of the paper's section 5.
ESTIMATORS = ("none", "kalman", "mmae")


def _f(default, unit: str, lo=None, hi=None, doc: str = "", n: int | None = None, kind: str = "float",
       lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None):
    """Field with unit, range and doc in its metadata.  ``n``: tuple length (None for a scalar);
    ``kind="choice"``: a string, one of ``choices``."""
    # "length" duplicates "n" under the name pysim.scenario's TOML converter reads.
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc,
            "n": n, "length": n, "kind": kind, "choices": choices}
    return field(default=default, metadata=meta)


@dataclass
class PlantModelConfig:
    """Design model of the plant: the numbers the controllers are designed on (joint space).

    Axis order of the triples: (x, y, z) in OGF/PF at the reference configuration; rotations about x
    are pitch, about y roll (the boresight is +y of PF), about z yaw (paper section 3.3).  Defaults
    follow the plant library's built-in description (cpp/transceiver/data/transceiver.sys, "sys");
    :func:`pysim.control.plant_model_from_core` derives them from ``pysim._core`` instead.
    """

    optical_gain: float = _f(K_OS, "px/rad", 0.0, None, "K_OS, focal-plane pixels per radian (paper eq. 8)",
                             lo_open=True)
    platform_inertia: tuple[float, ...] = _f((0.106, 0.060, 0.083), "kg m^2", 0.0, None,
                                             "platform inertia about x, y, z: J_xx, J_zz paper sec. 3.3; J_yy "
                                             "sys (assumption)", n=3, lo_open=True)
    umbilical_rot_stiffness: tuple[float, ...] = _f((0.0003098, 0.00031, 0.0003117), "N m/rad", 0.0, None,
                                                    "umbilical rotational stiffness about x, y, z: paper sec. "
                                                    "3.3 for x, z; y sys (assumption)", n=3)
    platform_mass: float = _f(6.0, "kg", 0.0, None, "platform mass (sys, assumption)", lo_open=True)
    umbilical_trans_stiffness: tuple[float, ...] = _f((0.6, 0.6, 0.6), "N/m", 0.0, None,
                                                      "umbilical translational stiffness along x, y, z (sys, "
                                                      "assumption: 0.05 Hz modes)", n=3)
    gimbal_inertia: tuple[float, ...] = _f((0.2336, 0.0836), "kg m^2", 0.0, None,
                                           "inertia outboard of the inner (azimuth) and outer (elevation) gimbal "
                                           "joints without the platform, which the soft isolator decouples at "
                                           "the 3 Hz crossover (sys mass properties)", n=2, lo_open=True)
    fsm_inertia: tuple[float, ...] = _f((8.0e-7, 8.0e-7), "kg m^2", 0.0, None,
                                        "FSM inertia about its two u-joint pins (sys: 25 mm, 20 g mirror)", n=2,
                                        lo_open=True)
    fsm_stiffness: tuple[float, ...] = _f((0.0126331, 0.0126331), "N m/rad", 0.0, None,
                                          "FSM u-joint spring (sys: 20 Hz, stiffer than the paper's 10 Hz, "
                                          "sec. 3.3)", n=2, lo_open=True)
    fsm_damping: tuple[float, ...] = _f((1.00531e-5, 1.00531e-5), "N m s/rad", 0.0, None,
                                        "FSM u-joint damping (sys: 5 % of critical)", n=2)
    fsm_px_per_rad: tuple[float, ...] = _f((2 * K_OS, 0.0, 0.0, -2 * math.cos(math.radians(22.5)) * K_OS),
                                           "px/rad", None, None,
                                           "downlink focal-plane motion (x, y) per FSM angle (1, 2), row-major "
                                           "2x2: pin 1 normal to the plane of incidence turns the beam by twice "
                                           "the angle (paper sec. 2.2), pin 2 in the plane by 2 cos(22.5 deg); "
                                           "signs from eq. 18 with the sys optics", n=4)


@dataclass
class LocalLoopConfig:
    """Local loops on the LVDT pose (paper sec. 3.3, Figure 4)."""

    position_bandwidth_hz: float = _f(30e-6, "Hz", 0.0, 1.0,
                                      "crossover of each position loop on the damped free platform "
                                      "(paper: 30 uHz)", lo_open=True)
    damping_translation: tuple[float, ...] = _f((6.0, 6.0, 6.0), "N s/m", 0.0, None,
                                                "electronic damping gain along x, y, z (design: c/m = 1/s like "
                                                "the paper's rotational c/J)", n=3)
    damping_rotation: tuple[float, ...] = _f((0.1, 0.1, 0.1), "N m s/rad", 0.0, None,
                                 "electronic damping gain about x, y, z (paper: c = 0.1 for pitch and yaw; "
                                 "roll the same, assumption)", n=3)
    damping_pole_hz: float = _f(10.0, "Hz", 0.0, None, "pole of the damping differentiator (paper: 10 Hz)",
                                lo_open=True)


@dataclass
class GimbalLoopConfig:
    """Gimbal angle/rate loops (paper sec. 3.3: 3 Hz open-loop bandwidth)."""

    crossover_hz: float = _f(3.0, "Hz", 0.0, None, "open-loop crossover (paper: 3 Hz)", lo_open=True)
    phase_margin_deg: float = _f(55.0, "deg", 30.0, 80.0, "design phase margin at crossover (design)")
    integral_ratio: float = _f(0.1, "-", 0.0, 0.5, "integral corner as a fraction of the crossover (design)")
    reference: tuple[float, ...] = _f((0.0, 0.0), "rad", -math.pi, math.pi, "inner and outer gimbal angle held", n=2)


@dataclass
class UplinkLoopConfig:
    """Uplink (platform pitch/yaw) loop on the focal-plane error (paper sec. 3.3)."""

    crossover_hz: float = _f(3.0, "Hz", 0.0, None, "open-loop crossover (paper: 3 Hz)", lo_open=True)
    lead_ratio: float = _f(25.0, "-", 1.0, 100.0,
                           "pole/zero ratio of the phase lead centred on the crossover (design)")
    boost_zero_hz: float = _f(0.3, "Hz", 0.0, None,
                              "zero of the lag-lead adding gain around 0.04 Hz (paper: extra gain near "
                              "0.04 Hz; design)", lo_open=True)
    boost_ratio: float = _f(100.0, "-", 1.0, 1e6,
                            "low-frequency gain of the lag-lead (its pole at boost_zero_hz/boost_ratio)")
    fsm_notch: bool = _f(True, "-", doc="notch the torque at the FSM resonance (as sampled at the frame rate) so "
                         "that the platform's motion does not ring the mirror (design)", kind="bool")
    fsm_notch_damping: float = _f(0.5, "-", 0.05, 2.0, "damping ratio of that notch's poles")
    latency_steps: int = _f(1, "steps", 0, None,
                            "delay from the end of a frame to the torque change, for the loop analysis "
                            "(DESIGN.md: the processing sees a frame one step after it completes)",
                            kind="int")
    estimator: str = _f("none", "-", doc="what the loop compares with the reference: the frame's centroid "
                        "(none, the paper's loop), a Kalman filter's estimate or the multiple-model adaptive "
                        "estimate (paper sec. 5; [control.estimator], docs/estimation.md)", kind="choice",
                        choices=ESTIMATORS)


@dataclass
class EstimatorConfig:
    """Model-based uplink spot estimator (paper sec. 5 future work; docs/estimation.md)."""

    disturbance_case: str = _f("mro-orbit-highrate", "-", doc="basebody PSD the disturbance model is fitted to "
                               "(pysim.environment.disturbance_psd; design: the paper scenario's case)",
                               kind="choice", choices=_DISTURBANCE_CASES)
    disturbance_scale: float = _f(1.0, "-", 0.0, 1e6, "amplitude factor on that PSD (as disturbance.scale)",
                                  lo_open=True)
    model_order: int = _f(3, "-", 2, 4, "basebody angle modelled as white noise integrated this many times "
                          "(design: 3 follows the f^-6 fall of the MRO cases above their band)", kind="int")
    fit_hz: float = _f(0.0, "Hz", 0.0, None, "frequency where the model PSD equals the case's; 0: where the "
                       "focal-plane disturbance PSD meets the centroid noise (design)")
    noise_psd_urad2_per_hz: float = _f(0.036, "urad^2/Hz", 0.0, None, "one-sided centroid-noise PSD, white "
                                       "(measured in the paper scenario: 0.036-0.037; paper Figure 6b: 0.0382)",
                                       lo_open=True)
    mmae_models: int = _f(5, "-", 2, 15, "disturbance models in the MMAE bank", kind="int")
    mmae_span: float = _f(100.0, "-", 1.0, 1e8, "ratio of the largest to the smallest disturbance intensity "
                          "of the bank, spaced geometrically around the fitted one (design)")
    mmae_floor: float = _f(1e-3, "-", 0.0, 0.05, "lower bound of every model probability, so that no model "
                           "dies and the bank can follow a change of disturbance (design; below 1 / "
                           "mmae_models by its range)")


@dataclass
class DownlinkLoopConfig:
    """Downlink loop on the FSM (paper sec. 3.3: 3 Hz with phase lead)."""

    crossover_hz: float = _f(3.0, "Hz", 0.0, None, "open-loop crossover (paper: 3 Hz)", lo_open=True)
    lead_ratio: float = _f(2.0, "-", 1.0, 100.0, "pole/zero ratio of the phase lead at crossover (design)")
    integral_zero_hz: float = _f(0.5, "Hz", 0.0, None,
                                 "zero of the second integrator (type-2 loop below it; design); 0 for a "
                                 "type-1 loop")
    notch: bool = _f(True, "-", doc="cancel the FSM resonance, as sampled at the frame rate (aliased if above "
                     "the frame Nyquist frequency), with a notch when it appears above 2 x the crossover "
                     "(design)", kind="bool")
    notch_damping: float = _f(0.5, "-", 0.05, 2.0, "damping ratio of the notch's poles (its zeros take the "
                              "FSM's own damping)")
    rolloff_hz: float = _f(0.0, "Hz", 0.0, None,
                           "optional second-order roll-off (design); 0 for none")
    rolloff_damping: float = _f(0.7, "-", 0.05, 2.0, "damping ratio of the roll-off")
    latency_steps: int = _f(1, "steps", 0, None, "as UplinkLoopConfig.latency_steps", kind="int")


@dataclass
class SpiralConfig:
    """Spiral search in detector space (paper eqs 26-29) and its command-path filters (eqs 24-25)."""

    speed_px_per_s: float = _f(50.0, "px/s", 0.0, None,
                               "path speed s_max (eq. 29; design: a 4 px window is crossed in 8 frames, enough "
                               "for the 3-frame AND)", lo_open=True)
    separation_px: float = _f(32.0, "px", 0.0, None,
                              "separation g of consecutive loops (eq. 28; design: two periods of the 16 px mode 1 "
                              "grid, so about four loops cross the array)", lo_open=True)
    filter_pole_hz: float = _f(10.0, "Hz", 0.0, None,
                               "double pole added to the inverse of eqs 24-25 (paper: near 10 Hz)",
                               lo_open=True)


@dataclass
class ProfileConfig:
    """Bessel filters that profile every reference change (paper sec. 3.3)."""

    order: int = _f(4, "-", 1, 8, "Bessel filter order", kind="int")
    uplink_bandwidth_hz: float = _f(0.2, "Hz", 0.0, None, "-3 dB frequency of the uplink reference profile",
                                    lo_open=True)
    downlink_bandwidth_hz: float = _f(0.5, "Hz", 0.0, None,
                                      "-3 dB frequency of the downlink (point-ahead) reference profile",
                                      lo_open=True)
    slew_bandwidth_hz: float = _f(0.2, "Hz", 0.0, None,
                                  "-3 dB frequency of the open-loop slew towards an initial uplink guess",
                                  lo_open=True)


@dataclass
class CommanderConfig:
    """Mode commander (paper sec. 3.4) and the loss-of-signal fallback."""

    and_samples: int = _f(3, "frames", 1, 100,
                          "consecutive valid frames needed to accept a detection (paper sec. 3.1: 3)",
                          kind="int")
    and_consistency_px: float = _f(4.0, "px", 0.0, None,
                                   "consecutive valid frames of the AND must have centroids this close (a "
                                   "window; beyond the paper: a noise window winning eq. 30's argmax is "
                                   "not a detection); 0 turns the check off")
    uplink_target_px: tuple[float, ...] = _f((40.0, 40.0), "px", 4.0, 124.0,
                                 "uplink target (x, y); a pixel corner, where the centroid is most "
                                 "sensitive (paper sec. 3.4; design)", n=2)
    point_ahead_px: tuple[float, ...] = _f((30.0, 20.0), "px", -60.0, 60.0,
                               "point-ahead offset of the downlink target (x, y) (assumption; the paper "
                               "assumes it is computed elsewhere)", n=2)
    boresight_px: tuple[float, ...] = _f((64.0, 64.0), "px", 0.0, 128.0, "uplink spot on boresight (paper eq. 7)", n=2)
    fold_offset_px: tuple[float, ...] = _f((26.0, 26.0), "px", -64.0, 64.0, "fold-mirror offset of the downlink spot "
                               "(paper eq. 18)", n=2)
    arrival_tol_px: float = _f(0.05, "px", 0.0, 10.0,
                               "mode 2 ends when the profiled reference is this close to the target",
                               lo_open=True)
    loss_timeout_s: float = _f(0.5, "s", 0.0, None,
                               "uplink invalid this long in mode 2 or 3 returns to mode 1 (beyond the paper)",
                               lo_open=True)
    downlink_wait_frames: int = _f(2, "frames", 1, 100,
                                   "frames after laser-on before the first downlink centroid is used "
                                   "(2: one spare frame in case the detector sees the laser a step late)",
                                   kind="int")


@dataclass
class ControlConfig:
    """Every gain, bandwidth, limit and target of the controllers and the mode commander."""

    plant: PlantModelConfig = field(default_factory=PlantModelConfig)
    local: LocalLoopConfig = field(default_factory=LocalLoopConfig)
    gimbal: GimbalLoopConfig = field(default_factory=GimbalLoopConfig)
    uplink: UplinkLoopConfig = field(default_factory=UplinkLoopConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    downlink: DownlinkLoopConfig = field(default_factory=DownlinkLoopConfig)
    spiral: SpiralConfig = field(default_factory=SpiralConfig)
    profile: ProfileConfig = field(default_factory=ProfileConfig)
    commander: CommanderConfig = field(default_factory=CommanderConfig)


# --------------------------------------------------------------------------------------- validation
def _expectation(meta) -> str:
    lo, hi = meta["lo"], meta["hi"]
    if meta["kind"] == "bool":
        return "true or false"
    if meta["kind"] == "choice":
        return "one of " + ", ".join(repr(c) for c in meta["choices"])
    kind = "an integer" if meta["kind"] == "int" else "a finite number"
    parts = []
    if lo is not None:
        parts.append(("> " if meta["lo_open"] else ">= ") + repr(lo))
    if hi is not None:
        parts.append(("< " if meta["hi_open"] else "<= ") + repr(hi))
    rng = (" " + " and ".join(parts)) if parts else ""
    unit = f" [{meta['unit']}]" if meta["unit"] not in ("", "-") else ""
    if meta["n"] is not None:
        return f"a list of {meta['n']} values, each {kind}{rng}{unit}"
    return f"{kind}{rng}{unit}"


def _check_scalar(v, meta) -> bool:
    if meta["kind"] == "bool":
        return isinstance(v, bool)
    if meta["kind"] == "choice":
        return isinstance(v, str) and v in meta["choices"]
    if isinstance(v, bool):
        return False
    if meta["kind"] == "int":
        if not isinstance(v, int):
            return False
    elif not isinstance(v, (int, float)) or not math.isfinite(v):
        return False
    lo, hi = meta["lo"], meta["hi"]
    if lo is not None and (v <= lo if meta["lo_open"] else v < lo):
        return False
    if hi is not None and (v >= hi if meta["hi_open"] else v > hi):
        return False
    return True


def _check_field(path: str, value, meta) -> None:
    ok: bool
    if meta["n"] is not None:
        ok = (isinstance(value, (tuple, list)) and len(value) == meta["n"]
              and all(_check_scalar(v, meta) for v in value))
    else:
        ok = _check_scalar(value, meta)
    if not ok:
        raise ValueError(f"{path} = {value!r}: expected {_expectation(meta)}")


def validate(config: ControlConfig, h: float | None = None, steps_per_frame: int | None = None,
             prefix: str = "control") -> None:
    """Check every field of ``config`` against its type and documented range.

    Parameters
    ----------
    config : ControlConfig
        The configuration to check.
    h, steps_per_frame : float and int, optional
        Communication step [s] and steps per detector frame; when given, the frequencies are also
        checked against the Nyquist frequencies of the rates they run at.
    prefix : str
        Key path of ``config`` in messages (the master passes its TOML table name).

    Raises
    ------
    ValueError
        Naming the field path, the value and what was expected.
    """
    if not isinstance(config, ControlConfig):
        raise ValueError(f"{prefix} = {config!r}: expected a ControlConfig")
    _validate_dc(config, prefix)
    c = config
    # Relations between fields.
    if c.uplink.crossover_hz * math.sqrt(c.uplink.lead_ratio) <= c.uplink.boost_zero_hz:
        raise ValueError(f"{prefix}.uplink.boost_zero_hz = {c.uplink.boost_zero_hz!r}: expected below the "
                         "lead pole (crossover_hz * sqrt(lead_ratio))")
    if c.downlink.integral_zero_hz >= c.downlink.crossover_hz:
        raise ValueError(f"{prefix}.downlink.integral_zero_hz = {c.downlink.integral_zero_hz!r}: expected "
                         f"below downlink.crossover_hz = {c.downlink.crossover_hz!r}")
    g = c.plant.fsm_px_per_rad
    if abs(g[0] * g[3] - g[1] * g[2]) < 1e-12 * max(abs(v) for v in g) ** 2:
        raise ValueError(f"{prefix}.plant.fsm_px_per_rad = {g!r}: expected an invertible 2x2 matrix")
    if h is None and steps_per_frame is None:
        return
    if not (isinstance(h, (int, float)) and not isinstance(h, bool) and math.isfinite(h) and h > 0):
        raise ValueError(f"h = {h!r}: expected a communication step > 0 s")
    if not (isinstance(steps_per_frame, int) and not isinstance(steps_per_frame, bool) and steps_per_frame >= 1):
        raise ValueError(f"steps_per_frame = {steps_per_frame!r}: expected an integer >= 1")
    nyq_fast = 0.5 / h
    nyq_frame = 0.5 / (h * steps_per_frame)
    up, dn = c.uplink, c.downlink
    # (field, its value, the frequency that must stay below half the Nyquist frequency, what it is, rate)
    checks = [
        ("local.damping_pole_hz", c.local.damping_pole_hz, c.local.damping_pole_hz, "", nyq_fast, "step"),
        ("gimbal.crossover_hz", c.gimbal.crossover_hz, c.gimbal.crossover_hz, "", nyq_fast, "step"),
        ("uplink.crossover_hz", up.crossover_hz, up.crossover_hz * math.sqrt(up.lead_ratio),
         "its lead pole crossover_hz * sqrt(lead_ratio)", nyq_frame, "frame"),
        ("downlink.crossover_hz", dn.crossover_hz, dn.crossover_hz * math.sqrt(dn.lead_ratio),
         "its lead pole crossover_hz * sqrt(lead_ratio)", nyq_frame, "frame"),
        ("downlink.rolloff_hz", dn.rolloff_hz, dn.rolloff_hz, "", nyq_frame, "frame"),
        ("spiral.filter_pole_hz", c.spiral.filter_pole_hz, c.spiral.filter_pole_hz, "", nyq_frame, "frame"),
        ("profile.uplink_bandwidth_hz", c.profile.uplink_bandwidth_hz, c.profile.uplink_bandwidth_hz, "",
         nyq_frame, "frame"),
        ("profile.downlink_bandwidth_hz", c.profile.downlink_bandwidth_hz, c.profile.downlink_bandwidth_hz, "",
         nyq_frame, "frame"),
        ("profile.slew_bandwidth_hz", c.profile.slew_bandwidth_hz, c.profile.slew_bandwidth_hz, "", nyq_frame,
         "frame"),
        ("estimator.fit_hz", c.estimator.fit_hz, c.estimator.fit_hz, "", nyq_frame, "frame"),
    ]
    for name, value, freq, what, nyq, rate in checks:
        if freq >= 0.5 * nyq:
            which = f" ({what} = {freq:g} Hz)" if what else ""
            raise ValueError(f"{prefix}.{name} = {value!r}{which}: expected below half the Nyquist frequency of "
                             f"the {rate} rate, {0.5 * nyq:g} Hz (h = {h} s, steps_per_frame = {steps_per_frame})")
    for name in ("uplink", "downlink"):
        lat = getattr(c, name).latency_steps
        if lat > steps_per_frame:
            raise ValueError(f"{prefix}.{name}.latency_steps = {lat!r}: expected <= steps_per_frame = "
                             f"{steps_per_frame}")


def _validate_dc(obj, path: str) -> None:
    for fl in fields(obj):
        value = getattr(obj, fl.name)
        p = f"{path}.{fl.name}"
        if fl.metadata:
            _check_field(p, value, fl.metadata)
        else:
            expected_type = type(fl.default_factory()) if fl.default_factory is not dataclasses.MISSING else None
            if expected_type is not None and not isinstance(value, expected_type):
                raise ValueError(f"{p} = {value!r}: expected a {expected_type.__name__} table")
            _validate_dc(value, p)


def config_from_dict(data: dict[str, Any], prefix: str = "control") -> ControlConfig:
    """Build a :class:`ControlConfig` from nested dicts (e.g. a TOML table), then validate it.

    Missing keys take their defaults; unknown keys and bad values raise ValueError naming the key path.
    Lists become tuples.
    """
    cfg = _from_dict(ControlConfig, data, prefix)
    validate(cfg, prefix=prefix)
    return cfg


def _from_dict(cls, data, path):
    if not isinstance(data, dict):
        raise ValueError(f"{path} = {data!r}: expected a table")
    known = {fl.name: fl for fl in fields(cls)}
    for key in data:
        if key not in known:
            raise ValueError(f"{path}.{key}: unknown key, expected one of {sorted(known)}")
    kwargs = {}
    for name, fl in known.items():
        if name not in data:
            continue
        v = data[name]
        if not fl.metadata:  # nested table
            kwargs[name] = _from_dict(type(fl.default_factory()), v, f"{path}.{name}")
        else:
            if isinstance(v, list):
                v = tuple(v)
            _check_field(f"{path}.{name}", v, fl.metadata)
            if fl.metadata["kind"] == "float":
                v = tuple(float(x) for x in v) if isinstance(v, tuple) else float(v)
            kwargs[name] = v
    return cls(**kwargs)


def describe(config_cls=ControlConfig, prefix: str = "control") -> list[tuple[str, str, str, str, Any]]:
    """Rows ``(key path, unit, range, doc, default)`` of every field, for docs and scenario help."""
    rows = []
    inst = config_cls()
    for fl in fields(config_cls):
        p = f"{prefix}.{fl.name}"
        if not fl.metadata:
            rows.extend(describe(type(fl.default_factory()), p))
        else:
            rows.append((p, fl.metadata["unit"], _expectation(fl.metadata), fl.metadata["doc"],
                         getattr(inst, fl.name)))
    return rows

