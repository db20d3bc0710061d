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
