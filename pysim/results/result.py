"""What one run produced, and its files (all or nothing)."""
from __future__ import annotations

import json
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xarray as xr

from . import plots
from .dataset import jsonable, write_netcdf


@dataclass
class Result:
    """What one run produced: ``summary`` (the dict of summary.json) and ``dataset`` (timeseries.nc).

    Attributes
    ----------
    summary : dict
        summary.json (docs/master.md), plus ``status`` ("completed" or "failed"), ``error`` and ``events``.
    dataset : xarray.Dataset
        timeseries.nc (docs/master.md); partial when the run failed.
    error : str or None
        The failure message (with the FMU's log) when the run failed.
    """

    summary: dict[str, Any]
    dataset: xr.Dataset
    error: str | None = None

    @property
    def ok(self) -> bool:
        """True when the run completed."""
        return self.error is None

    def save(self, out_dir: str | os.PathLike, figures: bool = True) -> list[Path]:
        """Write summary.json, timeseries.nc and (optionally) the figures into ``out_dir``.

        The files are written into a temporary folder beside ``out_dir`` and moved into place only
        when all of them are complete, so a failure while writing leaves nothing half-written.

        Returns
        -------
        list of Path
            The files written.
        """
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise NotADirectoryError(f"--out {out}: exists and is not a folder")
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
        try:
            names = ["summary.json", "timeseries.nc"]
            (tmp / "summary.json").write_text(json.dumps(jsonable(self.summary), indent=2) + "\n")
            write_netcdf(self.dataset, tmp / "timeseries.nc")
            if figures:
                names += [p.name for p in plots.save_figures(self.dataset, tmp, summary=self.summary)]
            out.mkdir(exist_ok=True)
            for name in names:
                os.replace(tmp / name, out / name)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return [out / n for n in names]
