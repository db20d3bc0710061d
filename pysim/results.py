"""Recording, statistics and the files of a closed-loop run (ICD.md: summary.json, timeseries.nc).

The master fills a :class:`Recorder` (preallocated arrays, one row per communication step); the run's
:class:`Result` holds the xarray Dataset made from it and the summary computed from that Dataset by
:func:`summarize`. Everything here works on a Dataset alone, so synthetic data tests it and a saved
``timeseries.nc`` can be analysed again later.

Units: focal-plane positions in pixels, angles in radians in the Dataset; the summary is in microradians
through the optical sensitivity K_OS = 1/8e-6 px/rad (paper eq. 8), i.e. 8 urad per pixel.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal
import xarray as xr

K_OS = 1.0 / 8e-6  #: [px/rad] optical sensitivity, paper eq. 8
URAD_PER_PX = 1e6 / K_OS  #: [urad/px] one pixel is 8 urad

#: Keys of summary.json in ICD order (the master adds the ones after ``requirements``).
SUMMARY_KEYS = (
    "scenario", "seed", "duration_s", "wall_time_s", "real_time_factor",
    "acquired", "t_detect_s", "t_mode2_s", "t_mode3_s",
    "uplink_jitter_urad", "downlink_jitter_urad", "downlink_inertial_jitter_urad",
    "centroid_noise_psd_urad2_per_hz", "requirements",
)


class Recorder:
    """Observer of a run: preallocated arrays, row ``k`` holds the state at ``t_k = t0 + k h``.

    The master writes the rows directly (attribute access into numpy arrays, no call per step) and
    sets :attr:`n` to the number of rows filled, so a run that stops early yields a partial record.

    Parameters
    ----------
    n_steps : int
        Number of communication steps of the run (rows).
    """

    def __init__(self, n_steps: int):
        if n_steps < 1:
            raise ValueError(f"Recorder: n_steps = {n_steps}, expected >= 1")
        n = int(n_steps)
        nan = np.nan
        self.capacity = n
        self.n = 0  #: rows filled
        self.mode = np.zeros(n, np.int8)
        self.uplink_valid = np.zeros(n, np.int8)
        self.downlink_on = np.zeros(n, np.int8)
        self.frame = np.zeros(n, np.int32)  # detector frame the flight software processed at this step
        # The plant's optics outputs, one row copy per step: uplink x, y, downlink x, y, az, el.
        self.optics = np.full((n, 6), nan)
        self.uplink_true = self.optics[:, 0:2]
        self.downlink_true = self.optics[:, 2:4]
        self.downlink_inertial = self.optics[:, 4:6]
        self.uplink_est = np.full((n, 2), nan)
        self.uplink_ref = np.full((n, 2), nan)
        self.downlink_est = np.full((n, 2), nan)
        self.downlink_ref = np.full((n, 2), nan)
        self.uplink_flux = np.full(n, nan)
        self.basebody_angle = np.full((n, 3), nan)
        #: rows where the frame-rate values (mode, flags, estimates, references, frame) were written;
        #: :meth:`fill_forward` holds them in the rows between
        self.sampled = np.zeros(n, bool)

    def fill_forward(self) -> None:
        """Hold each frame-rate value from its last sampled row over the rows that follow it."""
        n = self.n
        if n == 0:
            return
        rows = np.arange(n)
        idx = np.maximum.accumulate(np.where(self.sampled[:n], rows, 0))
        for a in (self.mode, self.uplink_valid, self.downlink_on, self.frame, self.uplink_est,
                  self.uplink_ref, self.downlink_est, self.downlink_ref):
            a[:n] = a[idx]

    def to_dataset(self, t0: float, h: float, attrs: dict[str, Any] | None = None) -> xr.Dataset:
        """Return the filled rows as the Dataset of ICD.md ``timeseries.nc``.

        Parameters
        ----------
        t0 : float
            [s] time of row 0.
        h : float
            [s] communication step; row k is at ``t0 + k h`` (integer steps, never accumulated).
        attrs : dict, optional
            Dataset attributes (scenario, seed, rates, events, ...).
        """
        n = self.n
        time = t0 + np.arange(n, dtype=np.float64) * h
        xy = ("time", "axis")

        def var(dims, data, units, long_name):
            return xr.Variable(dims, data[:n].copy(), {"units": units, "long_name": long_name})

        ds = xr.Dataset(
            {
                "mode": var(("time",), self.mode, "1", "mode commander state (1 search, 2 drag, 3 track)"),
                "uplink_true": var(xy, self.uplink_true, "px", "true uplink spot position"),
                "uplink_est": var(xy, self.uplink_est, "px", "estimated uplink centroid"),
                "uplink_ref": var(xy, self.uplink_ref, "px", "uplink loop reference"),
                "downlink_true": var(xy, self.downlink_true, "px", "true downlink spot position"),
                "downlink_est": var(xy, self.downlink_est, "px", "estimated downlink centroid"),
                "downlink_ref": var(xy, self.downlink_ref, "px", "downlink loop reference"),
                "downlink_inertial": var(("time", "angle"), self.downlink_inertial, "rad",
                                         "inertial direction of the downlink beam (eq. 19)"),
                "uplink_valid": var(("time",), self.uplink_valid, "1", "uplink valid flag of the latest frame (eq. 30 / 32, before the commander's AND)"),
                "uplink_flux": var(("time",), self.uplink_flux, "photons/s", "uplink signal flux at the array"),
                "basebody_angle": var(("time", "component"), self.basebody_angle, "rad",
                                      "small-angle basebody attitude 2 vec(q_IF2BB)"),
                "downlink_on": var(("time",), self.downlink_on, "1", "downlink laser on"),
                "frame": var(("time",), self.frame, "1",
                             "number of the detector frame the flight software processed at this step, 0 none"),
            },
            coords={
                "time": ("time", time, {"units": "s"}),
                "axis": ("axis", np.array(["x", "y"])),
                "angle": ("angle", np.array(["az", "el"])),
                "component": ("component", np.array(["x", "y", "z"])),
            },
            attrs=dict(attrs or {}),
        )
        return ds


# --------------------------------------------------------------------------------------------------
# Statistics on a Dataset
# --------------------------------------------------------------------------------------------------

def mode_entry_time(ds: xr.Dataset, mode: int) -> float | None:
    """Time [s] of the first step in ``mode``, None if the run never reached it."""
    hits = np.flatnonzero(ds["mode"].values == mode)
    return float(ds["time"].values[hits[0]]) if hits.size else None


def analysis_mask(ds: xr.Dataset, settle_s: float) -> np.ndarray:
    """Steps that count for the jitter figures: in mode 3, at least ``settle_s`` after mode 3 began.

    Parameters
    ----------
    ds : xarray.Dataset
        A run's time series.
    settle_s : float
        [s] settling time after the first entry into mode 3 (the point-ahead profile and the downlink
        loop's transient must be over).
    """
    t3 = mode_entry_time(ds, 3)
    if t3 is None:
        return np.zeros(ds.sizes["time"], bool)
    return (ds["mode"].values == 3) & (ds["time"].values >= t3 + settle_s)


def beam_jitter_urad(true_px: np.ndarray, ref_px: np.ndarray, mask: np.ndarray) -> list[float] | None:
    """1-sigma (standard deviation) per axis of true minus reference spot position, in urad.

    The mean is removed (a constant centroid bias is an offset, not jitter). None when fewer than two
    samples are selected.
    """
    err = (np.asarray(true_px) - np.asarray(ref_px))[mask]
    if err.shape[0] < 2:
        return None
    return [float(s) for s in err.std(axis=0) * URAD_PER_PX]


def inertial_jitter_urad(az_el_rad: np.ndarray, mask: np.ndarray) -> list[float] | None:
    """1-sigma per axis of the inertial downlink direction after settling, in urad.

    As the paper's Figure 6a (bottom) shows the motion about the pointing direction, a straight line
    (offset and drift, least squares) is removed from each axis over the selected samples before the
    standard deviation: the offset is the pointing direction itself and a drift over the window is not
    jitter. None when fewer than three samples are selected.
    """
    sel = np.asarray(az_el_rad)[mask]
    if sel.shape[0] < 3:
        return None
    detrended = scipy.signal.detrend(sel, axis=0, type="linear")
    return [float(s) for s in detrended.std(axis=0) * 1e6]


def frame_spans(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Steps at which the flight software received a new frame, and that frame's number.

    Returns
    -------
    steps : ndarray of int
        Row indices k where ``frame`` changed to a new, non-zero number.
    numbers : ndarray of int
        The frame numbers (1-based count of completed integrations).
    """
    fr = ds["frame"].values.astype(np.int64)
    prev = np.concatenate(([0], fr[:-1]))
    steps = np.flatnonzero((fr != prev) & (fr > 0))
    return steps, fr[steps]


def _frames_seen(ds: xr.Dataset, mask: np.ndarray):
    """The frames the flight software received at selected steps: step, estimate, and the mean true and
    reference uplink positions over each frame's integration.

    Frame n (1-based) integrates detector steps (n-1) N .. n N - 1, N = steps_per_frame; detector step
    j sees the spot at t_{j+1} (the plant's output after its step), so frame n's rows of ``uplink_true``
    are (n-1) N + 1 .. n N. Its estimate is at the row where ``frame`` became n.
    """
    spf = int(ds.attrs["steps_per_frame"])
    steps, numbers = frame_spans(ds)
    complete = (ds.sizes["time"] - 1) // spf  # frames whose rows are all recorded
    keep = (numbers <= complete) & mask[steps]
    steps, numbers = steps[keep], numbers[keep]

    def frame_mean(name):
        rows = ds[name].values[1:1 + complete * spf]
        return rows.reshape(complete, spf, 2).mean(axis=1)[numbers - 1]

    return steps, ds["uplink_est"].values[steps], frame_mean("uplink_true"), frame_mean("uplink_ref")


def centroid_noise_px(ds: xr.Dataset, mask: np.ndarray) -> np.ndarray:
    """Estimated minus true uplink centroid [px], one row per valid frame seen at a selected step; the
    true position is the mean over the frame's integration (see :func:`_frames_seen`)."""
    steps, est, true, _ = _frames_seen(ds, mask)
    valid = ds["uplink_valid"].values[steps].astype(bool)
    return (est - true)[valid].reshape(-1, 2)


def centroid_noise_psd(noise_px: np.ndarray, fs: float, nperseg: int = 256
                       ) -> tuple[np.ndarray, np.ndarray, list[float] | None]:
    """One-sided Welch PSD of the centroid noise, in urad^2/Hz, and its mean level per axis.

    Parameters
    ----------
    noise_px : ndarray (n, 2)
        Estimated minus true centroid per frame [px].
    fs : float
        [Hz] frame rate.
    nperseg : int
        Welch segment length (Hann window, half overlap); shortened to the record if longer.

    Returns
    -------
    f : ndarray
        [Hz] frequencies.
    psd : ndarray (len(f), 2)
        [urad^2/Hz] one-sided PSD per axis.
    mean : list of float or None
        Mean of the PSD over 0 < f < fs/2 (the DC bin is removed by the mean subtraction and the
        Nyquist bin is not doubled in a one-sided estimate, so both would bias the mean low). None if
        there are fewer than 16 frames.
    """
    x = np.asarray(noise_px, float) * URAD_PER_PX
    if x.shape[0] < 16:
        return np.zeros(0), np.zeros((0, 2)), None
    f, p = scipy.signal.welch(x, fs=fs, nperseg=min(nperseg, x.shape[0]), detrend="constant",
                              scaling="density", axis=0)
    inner = (f > 0) & (f < fs / 2)
    return f, p, [float(v) for v in p[inner].mean(axis=0)]


def noise_driven_jitter_urad(ds: xr.Dataset, mask: np.ndarray, nperseg: int = 256) -> list[float] | None:
    """Part of the uplink jitter driven by the centroid noise, per axis [urad], measured from the data.

    The frame-averaged tracking error e = true - ref responds to the centroid noise n through the
    closed loop; the disturbance is independent of n, so the part of e coherent with n is the
    noise-driven jitter: its PSD is |P_ne|^2 / P_nn (Welch cross- and auto-spectra), integrated over
    frequency. This is the measured counterpart of section 4's sqrt(PSD x loop bandwidth). A frame
    without a valid centroid gives the loop no measurement (it coasts): no noise enters then. None with
    fewer than 4 nperseg frames.
    """
    fs = 1.0 / (float(ds.attrs["h_s"]) * int(ds.attrs["steps_per_frame"]))
    _, est, true, ref = _frames_seen(ds, mask)
    if est.shape[0] < 4 * nperseg:
        return None
    noise = est - true
    nn = np.where(np.isfinite(noise), noise, 0.0) * URAD_PER_PX
    ee = (true - ref) * URAD_PER_PX
    out = []
    for a in range(2):
        f, pnn = scipy.signal.welch(nn[:, a], fs=fs, nperseg=nperseg)
        _, pne = scipy.signal.csd(nn[:, a], ee[:, a], fs=fs, nperseg=nperseg)
        coherent = np.abs(pne) ** 2 / np.where(pnn > 0, pnn, np.inf)
        out.append(float(math.sqrt(np.trapezoid(coherent, f))))
    return out


@dataclass
class Requirements:
    """Pointing requirements of section 4 (1 sigma per axis)."""

    uplink_jitter_urad: float = 2.0  #: [urad] quad-cell linear range of an 8 urad pixel
    downlink_inertial_jitter_urad: float = 0.9  #: [urad] signal at Earth for a 7 urad beam


def summarize(ds: xr.Dataset, *, scenario: str, seed: int, wall_time_s: float, settle_s: float,
              requirements: Requirements, psd_nperseg: int = 256,
              events: list[tuple[float, str]] | None = None) -> dict[str, Any]:
    """The run summary of ICD.md ``summary.json`` from a run's Dataset.

    Parameters
    ----------
    ds : xarray.Dataset
        The run's time series; attributes ``h_s`` and ``steps_per_frame`` are required.
    scenario, seed :
        Recorded as given.
    wall_time_s : float
        [s] wall time of the stepping loop.
    settle_s : float
        [s] settling time after entering mode 3, see :func:`analysis_mask`.
    requirements : Requirements
        The limits; ``met`` is true when the run acquired and every axis is within them.
    psd_nperseg : int
        Welch segment length for the centroid-noise PSD.
    events : list of (float, str), optional
        Scenario events (time [s], name); ``t_detect_s`` is the first ``detection`` event, or the entry
        into mode 2 when the flight software logged none.
    """
    h = float(ds.attrs["h_s"])
    spf = int(ds.attrs["steps_per_frame"])
    n = ds.sizes["time"]
    duration = n * h
    t2, t3 = mode_entry_time(ds, 2), mode_entry_time(ds, 3)
    t_detect = next((t for t, name in (events or []) if name == "detection"), t2)
    mask = analysis_mask(ds, settle_s)
    up = beam_jitter_urad(ds["uplink_true"].values, ds["uplink_ref"].values, mask)
    dn = beam_jitter_urad(ds["downlink_true"].values, ds["downlink_ref"].values, mask)
    inert = inertial_jitter_urad(ds["downlink_inertial"].values, mask)
    _, _, psd = centroid_noise_psd(centroid_noise_px(ds, mask), 1.0 / (h * spf), psd_nperseg)
    acquired = t3 is not None
    met = bool(acquired and up is not None and inert is not None
               and max(up) <= requirements.uplink_jitter_urad
               and max(inert) <= requirements.downlink_inertial_jitter_urad)
    return {
        "scenario": scenario,
        "seed": int(seed),
        "duration_s": duration,
        "wall_time_s": float(wall_time_s),
        "real_time_factor": duration / wall_time_s if wall_time_s > 0 else None,
        "acquired": acquired,
        "t_detect_s": t_detect,
        "t_mode2_s": t2,
        "t_mode3_s": t3,
        "uplink_jitter_urad": up,
        "downlink_jitter_urad": dn,
        "downlink_inertial_jitter_urad": inert,
        "centroid_noise_psd_urad2_per_hz": psd,
        "requirements": {
            "uplink_jitter_urad": requirements.uplink_jitter_urad,
            "downlink_inertial_jitter_urad": requirements.downlink_inertial_jitter_urad,
            "met": met,
        },
    }


# --------------------------------------------------------------------------------------------------
# The result of a run and its files
# --------------------------------------------------------------------------------------------------

@dataclass
class Result:
    """What one run produced: ``summary`` (the dict of summary.json) and ``dataset`` (timeseries.nc).

    Attributes
    ----------
    summary : dict
        ICD.md summary.json, plus ``status`` ("completed" or "failed"), ``error`` and ``events``.
    dataset : xarray.Dataset
        ICD.md timeseries.nc; partial when the run failed.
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
            (tmp / "summary.json").write_text(json.dumps(_jsonable(self.summary), indent=2) + "\n")
            _to_netcdf(self.dataset, tmp / "timeseries.nc")
            if figures:
                from . import plots

                names += [p.name for p in plots.save_figures(self.dataset, tmp, summary=self.summary)]
            out.mkdir(exist_ok=True)
            for name in names:
                os.replace(tmp / name, out / name)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return [out / n for n in names]


def _jsonable(x: Any) -> Any:
    """JSON-ready copy: numpy scalars to Python, NaN and inf to null (JSON has neither)."""
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def _to_netcdf(ds: xr.Dataset, path: Path) -> None:
    # netCDF attributes hold strings and numbers only: structured ones go in as JSON text.
    out = ds.copy()
    for k, v in list(out.attrs.items()):
        if isinstance(v, (dict, list, tuple)) and not _numeric_list(v):
            out.attrs[k] = json.dumps(_jsonable(v))
        elif v is None:
            out.attrs[k] = ""
        elif isinstance(v, bool):
            out.attrs[k] = int(v)
    engine = netcdf_engine()
    # netCDF-4 compresses losslessly: a 60 s run at 1 kHz shrinks several-fold.
    encoding = {v: {"zlib": True, "complevel": 4} for v in out.data_vars} if engine == "h5netcdf" else None
    out.to_netcdf(path, engine=engine, encoding=encoding)


def _numeric_list(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) > 0 and all(
        isinstance(e, (int, float, np.integer, np.floating)) and not isinstance(e, bool) for e in v)


def netcdf_engine() -> str:
    """``"h5netcdf"`` (netCDF-4) when its h5py back end is installed, else scipy's netCDF-3 writer.

    h5netcdf >= 1.5 no longer pulls in h5py, which it needs to write; the fallback keeps runs writing
    a standard netCDF file where h5py is missing.
    """
    try:
        import h5py  # noqa: F401
    except ImportError:
        return "scipy"
    return "h5netcdf"


def open_timeseries(path: str | os.PathLike) -> xr.Dataset:
    """Read a run's timeseries.nc back (JSON attributes such as ``events`` decoded)."""
    ds = xr.load_dataset(path)
    for k, v in list(ds.attrs.items()):
        if isinstance(v, str) and v[:1] in "[{":
            try:
                ds.attrs[k] = json.loads(v)
            except json.JSONDecodeError:
                pass
    return ds


def requirements_table(summary: dict[str, Any]) -> str:
    """The terminal table of the requirements: measured value per axis, limit, met or not."""
    req = summary.get("requirements", {})

    def fmt(v):
        return "-" if v is None else f"{v:.3f}"

    rows = [
        ("uplink jitter [urad, 1 sigma]", summary.get("uplink_jitter_urad"), req.get("uplink_jitter_urad")),
        ("downlink inertial jitter [urad, 1 sigma]", summary.get("downlink_inertial_jitter_urad"),
         req.get("downlink_inertial_jitter_urad")),
    ]
    lines = [f"{'requirement':42s} {'x / az':>8s} {'y / el':>8s} {'limit':>7s}  met"]
    for label, val, lim in rows:
        met = val is not None and lim is not None and max(val) <= lim
        a, b = (val if val is not None else [None, None])
        lines.append(f"{label:42s} {fmt(a):>8s} {fmt(b):>8s} {fmt(lim):>7s}  {'yes' if met else 'NO'}")
    extra = [("downlink focal-plane jitter [urad]", summary.get("downlink_jitter_urad")),
             ("centroid noise PSD [urad^2/Hz]", summary.get("centroid_noise_psd_urad2_per_hz"))]
    for label, val in extra:
        a, b = (val if val is not None else [None, None])
        lines.append(f"{label:42s} {fmt(a):>8s} {fmt(b):>8s}")
    times = ", ".join(f"{k[2:-2]} {fmt(summary.get(k))} s" for k in ("t_detect_s", "t_mode2_s", "t_mode3_s"))
    lines.append(f"acquired: {'yes' if summary.get('acquired') else 'NO'} ({times}); "
                 f"all requirements met: {'yes' if req.get('met') else 'NO'}")
    return "\n".join(lines)
