"""Controllers and mode commander of the PAT terminal (paper secs 3.3, 3.4; docs/control.md).

Interface for the master (keep it)::

    from pysim.control import ControlConfig, FlightSoftware, Frame, validate, config_from_dict

    cfg = config_from_dict(toml_table["control"])      # or ControlConfig(); validate(cfg)
    fsw = FlightSoftware(cfg, K_pose, K_vcf, h, steps_per_frame, processing)
    fsw.reset(initial_uplink_guess_px=None)              # before each run (also resets the processing)
    for k in range(n_steps):                             # t_k = t0 + k h
        frame = Frame(U, V, S, x0, y0) if a frame completed at step k - 1 else None
        cmd = fsw.step(k, lvdt_s, gimbal_angle, gimbal_rate, frame)
        # plant inputs: cmd.voicecoil_f (6), cmd.gimbal_tau (2), cmd.fsm_tau (2)
        # detector inputs: cmd.window_x0, cmd.window_y0 (64 each, int32), downlink flux on iff cmd.downlink_on
        # record: cmd.mode, cmd.uplink_valid, cmd.uplink_est/ref, cmd.downlink_est/ref (2 each, px)
    cmd.events  # [(k, "detection"), (k, "mode 2"), (k, "mode 3"), (k, "laser on"), ...]

``Commands`` is one preallocated object whose arrays are overwritten each step: copy what you keep.
Frame-rate outputs (windows, FSM torques, references, estimates, mode) change only in steps where a
frame arrives.  Events: :data:`EVENT_DETECTION` ("detection"), "mode 1", "mode 2", "mode 3"
(:data:`EVENT_MODE`), "laser on", "laser off", "downlink loop closed", "loss of signal".

``processing`` is any object with ``layout(mode, uplink_ref, downlink_ref) -> (x0, y0)`` and
``process(U, V, S, x0, y0, mode) -> result`` (``result.uplink_valid``, ``.uplink_centroid``,
``.downlink_centroid``, optionally ``.downlink_valid``); see :mod:`pysim.control.processing`.

``config.uplink.estimator`` ("none" by default, "kalman", "mmae") puts the model-based spot estimator of
:mod:`pysim.control.estimator` (``fsw.estimator``, an :class:`UplinkEstimator`; parameters in
``config.estimator``) between the centroid and the uplink compensator (docs/estimation.md).

``validate(config, h=None, steps_per_frame=None, prefix="control")`` raises ValueError naming the key
path (``control.uplink.crossover_hz = -3.0: expected ...``); ``config_from_dict`` also rejects unknown
keys; ``describe()`` lists every key with unit, range, source and default.

The designs are objects too: ``fsw.designs`` (:class:`~pysim.control.design.Designs`) holds every
:class:`~pysim.control.filters.DiscreteFilter` (continuous and discrete transfer functions,
``freqresp_c``/``freqresp_d``) and builds the sampled-data loops (``designs.all_loops()``) whose
``margins()``, ``closed_loop_poles()`` and ``noise_bandwidth_hz()`` the tests check;
``full_plant_loops(fsw)`` closes the same filters around ``pysim._core``'s plant linearisation,
``plant_model_from_core()`` reads the design-model numbers off it, and ``python -m pysim.control``
prints the margins table of docs/control.md.
"""
from __future__ import annotations

from .commander import (
    EVENT_DETECTION,
    EVENT_DOWNLINK_CLOSED,
    EVENT_LASER_OFF,
    EVENT_LASER_ON,
    EVENT_LOSS,
    EVENT_MODE,
    CommanderOutput,
    ModeCommander,
)
from .config import (
    CommanderConfig,
    ControlConfig,
    DownlinkLoopConfig,
    EstimatorConfig,
    GimbalLoopConfig,
    LocalLoopConfig,
    PlantModelConfig,
    ProfileConfig,
    SpiralConfig,
    UplinkLoopConfig,
    config_from_dict,
    describe,
    validate,
)
from .design import Designs, SampledLoop, design_controllers, margins_report
from .estimator import UplinkEstimator
from .filters import DiscreteFilter, Margins, bessel_profile, loop_margins
from .flight import Commands, FlightSoftware, Frame
from .linear_plant import core_linearization, full_plant_loops, plant_model_from_core
from .processing import Processing, ProcessingResult
from .spiral import Spiral

__all__ = [
    "EVENT_DETECTION",
    "EVENT_DOWNLINK_CLOSED",
    "EVENT_LASER_OFF",
    "EVENT_LASER_ON",
    "EVENT_LOSS",
    "EVENT_MODE",
    "CommanderConfig",
    "CommanderOutput",
    "Commands",
    "ControlConfig",
    "Designs",
    "DiscreteFilter",
    "DownlinkLoopConfig",
    "EstimatorConfig",
    "FlightSoftware",
    "Frame",
    "GimbalLoopConfig",
    "LocalLoopConfig",
    "Margins",
    "ModeCommander",
    "PlantModelConfig",
    "Processing",
    "ProcessingResult",
    "ProfileConfig",
    "SampledLoop",
    "Spiral",
    "SpiralConfig",
    "UplinkEstimator",
    "UplinkLoopConfig",
    "bessel_profile",
    "config_from_dict",
    "core_linearization",
    "describe",
    "design_controllers",
    "full_plant_loops",
    "loop_margins",
    "margins_report",
    "plant_model_from_core",
    "validate",
]
