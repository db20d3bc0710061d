"""
Focal-plane interface numbers shared by the C++ core (focal_plane.hpp)
"""
from __future__ import annotations
__all__: list[str] = ['ARRAY_PX', 'BORESIGHT_PX', 'FOLD_OFFSET_PX', 'K_OS', 'N_WINDOWS', 'READ_PIXELS', 'WINDOW_PX']
ARRAY_PX: int = 128
BORESIGHT_PX: tuple = (64.0, 64.0)
FOLD_OFFSET_PX: tuple = (26.0, 26.0)
K_OS: float = 125000.0
N_WINDOWS: int = 64
READ_PIXELS: int = 1024
WINDOW_PX: int = 4
