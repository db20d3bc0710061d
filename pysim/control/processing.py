"""The detector processing as the flight software sees it: one object passed in.

The flight software needs two things from the processing (developer "det"'s C++ code in
``pysim._core``, paper sections 3.1, 3.2, 3.4):

* ``layout(mode, uplink_ref, downlink_ref) -> (x0, y0)``: the 64 subwindow top-left columns and rows
  (int arrays; ``x0 < 0`` switches a window off) for mode 1 (fixed array), 2 (odd array centred on the
  rounded uplink reference) or 3 (one uplink and one downlink window);
* ``process(U, V, S, x0, y0, mode) -> result``: a frame's counters (ICD pixel order) read with that
  layout, giving at least ``result.uplink_valid`` (bool: the frame's overall flag, eq. 30 in mode 1,
  eq. 32 in modes 2-3, *before* any multi-frame AND, which the mode commander applies),
  ``result.uplink_centroid`` (2 floats, px, whole-array coordinates, eqs 31/33) and
  ``result.downlink_centroid`` (2 floats, px); optionally ``result.downlink_valid`` (bool).

An optional ``reset()`` is called by :meth:`FlightSoftware.reset`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Processing", "ProcessingResult", "check_processing"]


@dataclass
class ProcessingResult:
    """A frame's processing output in the form the flight software reads."""

    uplink_valid: bool = False
    uplink_centroid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  #: [px] (x, y)
    downlink_valid: bool = False
    downlink_centroid: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))  #: [px] (x, y)


@runtime_checkable
class Processing(Protocol):
    """Interface of the processing object handed to :class:`~pysim.control.FlightSoftware`."""

    def layout(self, mode: int, uplink_ref, downlink_ref):  # pragma: no cover - protocol
        ...

    def process(self, U, V, S, x0, y0, mode: int):  # pragma: no cover - protocol
        ...


def check_processing(processing) -> None:
    """Raise TypeError unless ``processing`` has callable ``layout`` and ``process`` methods."""
    for name in ("layout", "process"):
        if not callable(getattr(processing, name, None)):
            raise TypeError(f"processing = {processing!r}: expected an object with a {name}() method "
                            "(see pysim.control.processing)")


_ENUMS = {
    "statistic": ("Statistic", {"square-law": "SquareLaw", "background-robust": "BackgroundRobust"}),
    "threshold": ("ThresholdMethod", {"gaussian": "Gaussian", "chi-square": "ChiSquare",
                                      "exact-poisson": "ExactPoisson"}),
    "mode2_weighting": ("Mode2Weighting", {"z": "Z", "equal": "Equal"}),
    "background_mode": ("BackgroundMode", {"global": "Global", "local": "Local"}),
    "centroid_statistic": ("CentroidStatistic", {"detection": "Detection", "phase-locked": "PhaseLocked"}),
}


def processing_config(cfg, frame_time: float | None = None):
    """``pysim._core.processing.Config`` from the scenario's [processing] table.

    ``and_samples`` is 1: the 3-sample AND of section 3.1 is applied by the mode commander.
    ``frame_time`` [s] (the scenario's h x steps_per_frame) sets the phase tracker's loop bandwidth.
    """
    from .. import _core

    P = _core.processing
    c = P.Config()
    for name, value in vars(cfg).items():
        if name in _ENUMS:
            enum, names = _ENUMS[name]
            value = getattr(getattr(P, enum), names[value])
        setattr(c, name, value)
    c.and_samples = 1
    if frame_time is not None:
        c.frame_time = frame_time
    problem = c.check()
    if problem:
        raise ValueError(f"[processing]: {problem}")
    return c


class DetectorProcessing:
    """The C++ processing (``pysim._core.processing.Processor``) behind the flight software's interface
    (``layout`` and ``process``, see :mod:`pysim.control.processing`).

    Parameters
    ----------
    cfg : pysim.scenario.ProcessingConfig
        The scenario's [processing] table.
    frame_time : float, optional
        [s] time between frames, for the phase tracker (default: the processing's 10 ms).
    """

    def __init__(self, cfg, frame_time: float | None = None):
        from .. import _core

        self.processor = _core.processing.Processor(processing_config(cfg, frame_time))
        self._result = ProcessingResult

    def reset(self) -> None:
        """Forget the background estimate and the trigger state (start of a run)."""
        self.processor.reset()

    def layout(self, mode, uplink_ref, downlink_ref):
        """(x0, y0) of the 64 windows for ``mode`` around the (rounded) references."""
        return self.processor.layout(int(mode), uplink_ref, downlink_ref)

    def process(self, U, V, S, x0, y0, mode):
        """One frame: the flight software's result (valid flag before the commander's AND, centroids)."""
        d = self.processor.process(U, V, S, x0, y0, int(mode))
        return self._result(bool(d["uplink_valid"]), d["uplink_centroid"], bool(d["downlink_valid"]),
                            d["downlink_centroid"])
