"""pysim: simulation of pointing, acquisition and tracking (PAT) for deep-space optical terminals.

The C++ core is exposed as ``pysim._core`` and as FMI co-simulation FMUs installed in ``pysim/fmus``.
"""
from __future__ import annotations

import os
from pathlib import Path

__version__ = "0.1.0"

# A plain CMake build (no pip) stages _core and the FMUs in <build>/python/pysim; PYSIM_BUILD_DIR=<build>
# makes them importable beside the source tree, for development.
_build_dir = os.environ.get("PYSIM_BUILD_DIR")
if _build_dir:
    __path__.append(str(Path(_build_dir) / "python" / "pysim"))  # noqa: F821 (package __path__)

FMU_NAMES = ("TransceiverPlant", "PhotonCountingDetector")


def fmu_path(name: str, fmi_version: int = 2) -> Path:
    """Return the path of an installed FMU.

    Parameters
    ----------
    name : str
        ``"TransceiverPlant"`` or ``"PhotonCountingDetector"``.
    fmi_version : int
        2 for the FMI 2.0 build, 3 for the FMI 3.0 build.
    """
    if name not in FMU_NAMES:
        raise ValueError(f"fmu_path: name={name!r}, expected one of {FMU_NAMES}")
    if fmi_version not in (2, 3):
        raise ValueError(f"fmu_path: fmi_version={fmi_version!r}, expected 2 or 3")
    filename = f"{name}.fmu" if fmi_version == 2 else f"{name}-fmi3.fmu"
    for folder in __path__:  # noqa: F821
        candidate = Path(folder) / "fmus" / filename
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"fmu_path: {filename} is not installed (looked in {list(__path__)})")  # noqa: F821


def __getattr__(attr: str):
    # The heavier parts load on first use, so `import pysim` stays cheap.
    if attr in ("run", "load_scenario"):
        from . import api

        return getattr(api, attr)
    raise AttributeError(f"module 'pysim' has no attribute {attr!r}")
