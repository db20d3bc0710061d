"""Markdown margin tables of every loop (docs/control.md, docs/estimation.md): ``python -m pysim.control.analysis``."""
from __future__ import annotations

import numpy as np

from ..config import ControlConfig
from ..design import design_controllers
from ..estimator import UplinkEstimator
from ..step_rate import step_rate_system
from .estimator_loops import estimator_loops, full_plant_estimator_loops
from .linear_plant import core_linearization, full_plant_loops
from .loops import SampledLoop, design_loops

__all__ = ["core_plant_matrices", "environment_disturbance_psd", "estimator_margins_report", "margins_report"]


def environment_disturbance_psd(config: ControlConfig):
    """The basebody PSD of ``config.estimator`` as the master hands it to the flight software:
    ``f -> pysim.environment.disturbance_psd(disturbance_case, f, scale=disturbance_scale)``."""
    from ...environment import disturbance_psd

    case, scale = config.estimator.disturbance_case, config.estimator.disturbance_scale
    return lambda f_hz: disturbance_psd(case, f_hz, scale=scale)


def core_plant_matrices() -> tuple[np.ndarray, np.ndarray]:
    """``K_pose`` (eq. 4) and ``K_vcf`` (eq. 5) of the plant library's built-in description."""
    from ... import _core

    plant = _core.transceiver.Plant(_core.transceiver.PlantParams())
    return np.asarray(plant.K_pose()), np.asarray(plant.K_vcf())


def _table(rows: list[tuple[str, SampledLoop]], with_rate: bool) -> str:
    """Markdown rows of each loop's crossovers, margins and stability."""
    head = "| plant | loop |" + (" rate [Hz] |" if with_rate else "") + (
        " crossover [Hz] | gain margin [dB] | lower gain margin [dB] | phase margin [deg] | closed loop stable |")
    lines = [head, "|---|---|" + ("---|" if with_rate else "") + "---|---|---|---|---|"]
    for where, lp in rows:
        m = lp.margins(n=4000)
        fc = ", ".join(f"{f:.3g}" for f in m.crossover_hz)
        rate = f" {1 / lp.dt:g} |" if with_rate else ""
        lines.append(f"| {where} | {lp.name.replace('full plant: ', '')} |{rate} {fc} | {m.gain_margin_db:.1f} | "
                     f"{m.lower_gain_margin_db:.1f} | {m.phase_margin_deg:.1f} | "
                     f"{'yes' if lp.is_stable() else 'NO'} |")
    return "\n".join(lines)


def margins_report(config: ControlConfig | None = None, h: float = 1e-3, steps_per_frame: int = 10,
                   full_plant: bool = True) -> str:
    """Markdown table of every loop's crossover and margins (docs/control.md is made with it).

    Parameters
    ----------
    config : ControlConfig, optional
        Default: ``ControlConfig()``.
    h, steps_per_frame : float, int
        Rates.
    full_plant : bool
        Also analyse the loops on ``pysim._core``'s linearisation (with the step-rate system the
        flight software would step with the plant's ``K_pose`` and ``K_vcf``) when it is built.
    """
    config = config or ControlConfig()
    d = design_controllers(config, h, steps_per_frame)
    rows = [("design model", lp) for lp in design_loops(d)]
    if full_plant:
        try:
            lin = core_linearization()
            sys = step_rate_system(d, *core_plant_matrices())
            rows += [("pysim._core linearisation", lp) for lp in full_plant_loops(d, sys, lin)]
        except ImportError:
            pass
    return _table(rows, with_rate=True)


def estimator_margins_report(config: ControlConfig, h: float = 1e-3, steps_per_frame: int = 10,
                             full_plant: bool = True) -> str:
    """Markdown table of the uplink loops' margins with the estimator in the loop (docs/estimation.md).

    The estimator's disturbance model is fitted to the environment's PSD of ``config.estimator``.
    """
    d = design_controllers(config, h, steps_per_frame)
    est = UplinkEstimator(config, d, environment_disturbance_psd(config))
    rows = [("design model", lp) for lp in estimator_loops(d, est)]
    if full_plant:
        try:
            sys = step_rate_system(d, *core_plant_matrices())
            rows += [("pysim._core linearisation", lp) for lp in full_plant_estimator_loops(d, sys, est)]
        except ImportError:
            pass
    return _table(rows, with_rate=False)
