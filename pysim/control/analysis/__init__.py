"""Analysis of the flight software: loops, margins, the plant library's linearisation, estimator loops.

Nothing in the runtime (:mod:`pysim.control`) imports this package; it imports the runtime's public
objects (the filters of :class:`~pysim.control.Designs`, the :class:`~pysim.control.StepRateSystem`
the flight software steps, the :class:`~pysim.control.UplinkEstimator`) and may import
:mod:`pysim.environment` and ``pysim._core``.

* :mod:`.loops`: :class:`SampledLoop`, :func:`loop_margins`, the one-axis design-model loops
  (:func:`design_loops`).
* :mod:`.linear_plant`: :func:`core_linearization`, :func:`plant_model_from_core`, and
  :func:`full_plant_loops` (every loop on the full linearised plant, loop at a time).
* :mod:`.estimator_loops`: the uplink loops with the estimator in them, :func:`predicted_jitter`.
* :mod:`.report`: the margin tables of docs/control.md and docs/estimation.md
  (``python -m pysim.control.analysis``).
"""
from __future__ import annotations

from .estimator_loops import estimator_loops, estimator_system, full_plant_estimator_loops, predicted_jitter
from .linear_plant import (
    close_diag,
    core_linearization,
    fast_closed_loop,
    frame_rate_plant,
    full_plant_loops,
    plant_model_from_core,
    step_rate_loops,
)
from .loops import (
    Margins,
    SampledLoop,
    design_loops,
    downlink_loop,
    downlink_loops,
    eq24_25_response,
    gimbal_loop,
    gimbal_loops,
    local_loop,
    local_loops,
    loop_margins,
    platform_axis_fast,
    uplink_command_path,
    uplink_loop,
    uplink_loops,
)
from .report import core_plant_matrices, environment_disturbance_psd, estimator_margins_report, margins_report

__all__ = [
    "Margins",
    "SampledLoop",
    "close_diag",
    "core_linearization",
    "core_plant_matrices",
    "design_loops",
    "downlink_loop",
    "downlink_loops",
    "environment_disturbance_psd",
    "eq24_25_response",
    "estimator_loops",
    "estimator_margins_report",
    "estimator_system",
    "fast_closed_loop",
    "frame_rate_plant",
    "full_plant_estimator_loops",
    "full_plant_loops",
    "gimbal_loop",
    "gimbal_loops",
    "local_loop",
    "local_loops",
    "loop_margins",
    "margins_report",
    "plant_model_from_core",
    "platform_axis_fast",
    "predicted_jitter",
    "step_rate_loops",
    "uplink_command_path",
    "uplink_loop",
    "uplink_loops",
]
