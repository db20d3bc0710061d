"""Scenarios: every parameter of a closed-loop run, read from TOML and checked before anything runs.

A scenario file has a few top-level keys and one table per part of the simulation::

    name = "paper"
    description = "..."
    duration_s = 60.0
    seed = 1
    stop_at_mode3 = false

    [rates]           communication step and detector frame
    [disturbance]     basebody motion case and scale (pysim.environment.disturbance)
    [scintillation]   uplink scintillation case and turbulence (pysim.environment.scintillation)
    [link]            beacon link budget (pysim.environment.LinkBudget)
    [plant]           TransceiverPlant.fmu parameters
    [detector]        PhotonCountingDetector.fmu parameters and the downlink flux
    [processing]      detector processing (pysim._core.processing)
    [control.*]       the flight software's ControlConfig (pysim.control, docs/control.md)
    [initial_error]   pointing error of the star-tracker placement
    [analysis]        settling time and PSD settings of the summary
    [requirements]    the pointing requirements

Every key, its type, unit and range is in docs/master.md. Unknown keys, wrong types and out-of-range
values raise :class:`ScenarioError`, whose message names the file, the key path, the value and what was
expected; the command line turns it into exit code 2.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .control import ControlConfig, config_from_dict as _control_from_dict, validate as _control_validate
from .environment import DISTURBANCE_CASES as _DIST, SCINTILLATION_CASES as _SCINT
from .environment import LinkBudget as _LinkBudget
from .environment.scintillation import HV57_WIND_M_S as _HV57_WIND
from .results import Requirements, Result

BUILTIN_DIR = Path(__file__).with_name("scenarios")

DISTURBANCE_CASES = tuple(_DIST)
SCINTILLATION_CASES = tuple(_SCINT)


class ScenarioError(ValueError):
    """A scenario (file, key or value) is not acceptable; the message says where and why."""


def param(default: Any, doc: str, unit: str = "-", *, lo: float | None = None, hi: float | None = None,
          lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None,
          length: int | None = None) -> Any:
    """A scenario key: default, documentation, unit and the accepted range (checked on load)."""
    meta = dict(doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open, choices=choices,
                length=length)
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda: list(default), metadata=meta)
    return field(default=default, metadata=meta)


# --------------------------------------------------------------------------------------------------
# The tables of a scenario file
# --------------------------------------------------------------------------------------------------

@dataclass
class Rates:
    """[rates] communication step and detector integration (DESIGN.md defaults)."""

    h_s: float = param(1e-3, "communication step h", "s", lo=1e-6, hi=0.1)
    steps_per_frame: int = param(10, "steps per detector integration (T_int = steps_per_frame h)",
                                 lo=1, hi=10000)


@dataclass
class DisturbanceConfig:
    """[disturbance] basebody attitude motion (paper 2.3)."""

    case: str = param("mro-orbit-highrate", "pysim.environment.disturbance case or attitude file "
                      "(relative to the scenario file)")
    scale: float = param(1.0, "factor on the attitude motion, for trade studies", lo=0.0, hi=1e3)


@dataclass
class ScintillationConfig:
    """[scintillation] uplink irradiance case and turbulence options (paper 2.4)."""

    case: str = param("8beam-20urad", "pysim.environment.scintillation case or data file "
                      "(relative to the scenario file)")
    wind_speed_m_s: float = param(_HV57_WIND, "transverse wind speed of the frozen-flow turbulence "
                                  "(default the Hufnagel-Valley 5/7 rms wind)", "m/s", lo=0.0, lo_open=True,
                                  hi=1e3)
    zenith_deg: float = param(70.0, "zenith angle of the ground station (paper 2.4: 70 deg)", "deg",
                              lo=0.0, hi=89.0)
    distribution: str = param("gamma-gamma", "irradiance distribution of one beam",
                              choices=("gamma-gamma", "lognormal"))
    n_beams: int = param(1, "data files only: beams whose total power multiplies the file's "
                         "per-watt irradiance", lo=1, hi=1000)


_LB = _LinkBudget()


@dataclass
class LinkConfig:
    """[link] beacon link budget: irradiance (W/m^2 per W) to photons/s at the detector
    (pysim.environment.LinkBudget; sources in docs/environment.md)."""

    wavelength_m: float = param(_LB.wavelength_m, "beacon wavelength", "m", lo=1e-7, hi=1e-4)
    power_per_beam_w: float = param(_LB.power_per_beam_w, "transmitted power of each beam", "W",
                                    lo=0.0, lo_open=True, hi=1e6)
    range_m: float = param(_LB.range_m, "Earth-spacecraft range (paper 2.4: 2.4 AU)", "m",
                           lo=1e3, hi=1e14)
    rx_aperture_diameter_m: float = param(_LB.rx_aperture_diameter_m, "flight receive aperture", "m",
                                          lo=0.0, lo_open=True, hi=100.0)
    rx_optics_transmission: float = param(_LB.rx_optics_transmission, "receive optics throughput",
                                          lo=0.0, lo_open=True, hi=1.0)
    detector_efficiency: float = param(_LB.detector_efficiency, "photon-detection efficiency",
                                       lo=0.0, lo_open=True, hi=1.0)
    zenith_transmission: float = param(_LB.zenith_transmission, "clear-sky transmission at zenith",
                                       lo=0.0, lo_open=True, hi=1.0)


@dataclass
class PlantConfig:
    """[plant] TransceiverPlant.fmu parameters."""

    lvdt_noise_density: float = param(1e-9, "LVDT white noise density (lvdt.noise_density)", "m/sqrt(Hz)",
                                      lo=0.0, hi=1e-3)


@dataclass
class DetectorConfig:
    """[detector] PhotonCountingDetector.fmu parameters (docs/detector.md) and the downlink beam flux."""

    slot_time_s: float = param(1e-6, "command-channel slot T_s (slot_time); 4 slots per square-wave period",
                               "s", lo=0.0, lo_open=True, hi=1e-2)
    counter_offset: float = param(0.0, "up-down counter offset E as a fraction of a slot (counter_offset)",
                                  lo=0.0, hi=1.0, hi_open=True)
    background_flux: float = param(1e4, "uniform background per pixel (background.flux)",
                                   "photons/s/pixel", lo=0.0, hi=1e12)
    background_file: str = param("", "non-uniform background map added to the uniform one "
                                 "(background.file, relative to the scenario file); \"\" for none")
    uplink_sigma_px: float = param(0.3, "Gaussian uplink spot width (uplink.sigma)", "px",
                                   lo=0.0, lo_open=True, hi=64.0)
    downlink_sigma_px: float = param(0.3, "Gaussian downlink spot width (downlink.sigma)", "px",
                                     lo=0.0, lo_open=True, hi=64.0)
    earth_diameter_px: float = param(4.0, "Earth disc diameter (earth.diameter)", "px", lo=0.0, hi=128.0)
    earth_flux: float = param(5e4, "Earth brightness per fully lit pixel (earth.flux)", "photons/s/pixel",
                              lo=0.0, hi=1e12)
    earth_phase: float = param(1.0, "Earth phase: 1 full, 0.5 half, smaller crescent (earth.phase)",
                               lo=0.0, hi=1.0)
    earth_offset_px: list[float] = param([1.4142135623730951, 1.4142135623730951],
                                         "Earth centre minus uplink spot (earth.offset): half a diameter, "
                                         "the beacon on the Earth's north-west limb", "px", length=2,
                                         lo=-1e3, hi=1e3)
    earth_bright_limb_angle: float = param(-2.356194490192345, "direction of the lit limb from the Earth "
                                           "centre (earth.bright_limb_angle)", "rad", lo=-7.0, hi=7.0)
    downlink_flux: float = param(1e7, "downlink beam flux on the array while the laser is on "
                                 "(downlink.flux)", "photons/s", lo=0.0, hi=1e15)


@dataclass
class ProcessingConfig:
    """[processing] the detector processing (pysim._core.processing.Config, docs/processing.md).

    The multi-frame AND of section 3.1 is the mode commander's (``control.commander.and_samples``):
    the processing itself runs with ``and_samples = 1`` so that the AND is applied once.
    """

    statistic: str = param("square-law", "per-pixel statistic W: U^2 + V^2 or U^2 + V^2 - 2 S (sec. 2.5)",
                           choices=("square-law", "background-robust"))
    threshold: str = param("chi-square", "eq. 22 threshold: the paper's Gaussian approximation, the "
                           "chi-square it approximates, or the exact Poisson distribution",
                           choices=("gaussian", "chi-square", "exact-poisson"))
    pfa: float = param(1e-4, "design false-alarm probability per window and frame", lo=0.0, lo_open=True,
                       hi=0.5)
    min_threshold: float = param(1.0, "floor of the threshold gamma", "counts^2", lo=0.0, hi=1e12)
    schmitt: bool = param(False, "Schmitt trigger on the detection statistic (sec. 3.1 option)")
    schmitt_release_pfa: float = param(0.5, "the Schmitt trigger releases below the threshold of this PFA",
                                       lo=0.0, lo_open=True, hi=1.0)
    mode2_size: int = param(3, "odd n: mode 2 uses an n x n array of windows (sec. 3.4: 3)", lo=1, hi=7)
    mode2_weighting: str = param("z", "eq. 33 weights: Z(k) (pooled centroid) or equal",
                                 choices=("z", "equal"))
    track_window: int = param(4, "mode 3 uplink window side, 4 or 2 (sec. 5 future work)", "px",
                              choices=(2, 4))
    mode3_background_windows: int = param(0, "spare mode 1 windows read in mode 3 for the background",
                                          lo=0, hi=62)
    background_mode: str = param("global", "background estimate for the thresholds: one global, or "
                                 "per window", choices=("global", "local"))
    background_init: float = param(-1.0, "initial background estimate; < 0: from the first frame",
                                   "counts/pixel/frame", lo=-1.0, hi=1e12)
    background_gain: float = param(1.0, "per-frame smoothing gain of the background estimate",
                                   lo=0.0, lo_open=True, hi=1.0)
    downlink_subtract_background: bool = param(False, "subtract the background from S in the downlink "
                                               "centroid (paper: plain S)")
    downlink_detect_sigma: float = param(5.0, "downlink valid when its window's excess S exceeds this many "
                                         "Poisson sigmas of the background", lo=0.0, hi=1e3)
    centroid_statistic: str = param("detection", "mode 3 uplink centroid statistic: the detection statistic "
                                    "W, or the linear statistic on the tracked beacon phase once locked (sec. 5 "
                                    "future work; use with track_window = 2, docs/processing.md)",
                                    choices=("detection", "phase-locked"))
    phase_loop_order: int = param(2, "order of the beacon-phase tracking loop (2 also follows a clock-rate "
                                  "offset)", choices=(1, 2))
    phase_loop_bandwidth: float = param(1.0, "one-sided noise bandwidth of the phase tracker", "Hz", lo=0.0,
                                        lo_open=True, hi=5.0)
    phase_lock_max_error: float = param(0.1, "lock when the predicted phase-error std is below this", "slots",
                                        lo=0.0, lo_open=True, hi=1.0)
    phase_hold_frames: int = param(100, "frames without a flagged window before the phase tracker restarts",
                                   "frames", lo=1, hi=1000000)
    phase_min_snr: float = param(1.0, "a locked frame keeps W unless its window's sum of the linear statistic "
                                 "exceeds this many sigmas", lo=0.0, hi=1e6)


@dataclass
class InitialErrorConfig:
    """[initial_error] uplink pointing error left by the star-tracker placement (paper 3.4)."""

    sigma_px: float = param(75.0, "1-sigma per axis of the random part (120 arcsec star tracker = 75 px)",
                            "px", lo=0.0, hi=1e4)
    offset_px: list[float] = param([0.0, 0.0], "fixed part, added to the random draw", "px", length=2,
                                   lo=-1e4, hi=1e4)


@dataclass
class AnalysisConfig:
    """[analysis] how the summary is computed."""

    settle_s: float = param(5.0, "settling time after entering mode 3 before the jitter statistics",
                            "s", lo=0.0, hi=1e6)
    psd_nperseg: int = param(256, "Welch segment length of the centroid-noise PSD (frames)", lo=16,
                             hi=1 << 20)


@dataclass
class RequirementsConfig:
    """[requirements] pointing requirements, 1 sigma per axis (paper section 4)."""

    uplink_jitter_urad: float = param(2.0, "uplink jitter limit", "urad", lo=0.0, lo_open=True, hi=1e6)
    downlink_inertial_jitter_urad: float = param(0.9, "inertial downlink jitter limit", "urad",
                                                 lo=0.0, lo_open=True, hi=1e6)


@dataclass
class Scenario:
    """Every parameter of a closed-loop run. Built from TOML by :func:`load_scenario`."""

    name: str = param("unnamed", "scenario name, recorded in summary.json")
    description: str = param("", "one line for `pysim scenarios`")
    duration_s: float = param(60.0, "simulated time", "s", lo=0.0, lo_open=True, hi=1e6)
    seed: int = param(1, "master seed; every random stream is derived from it", lo=0, hi=2**63 - 1)
    stop_at_mode3: bool = param(False, "end the run when mode 3 is first reached (acquisition studies)")
    rates: Rates = field(default_factory=Rates)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    scintillation: ScintillationConfig = field(default_factory=ScintillationConfig)
    link: LinkConfig = field(default_factory=LinkConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    processing: ProcessingConfig = field(default_factory=ProcessingConfig)
    initial_error: InitialErrorConfig = field(default_factory=InitialErrorConfig)
    analysis: AnalysisConfig = field(default_factory=AnalysisConfig)
    requirements: RequirementsConfig = field(default_factory=RequirementsConfig)
    control: ControlConfig = field(default_factory=ControlConfig,
                                   metadata=dict(builder=lambda table, where: _control_from_dict(table, where)))
    source: str = field(default="<defaults>", metadata=dict(internal=True))  # file it came from

    @property
    def n_steps(self) -> int:
        """Number of communication steps, ``duration_s / h_s`` (checked to be an integer on load)."""
        return int(round(self.duration_s / self.rates.h_s))

    def link_budget(self) -> _LinkBudget:
        """The [link] table as :class:`pysim.environment.LinkBudget`."""
        return _LinkBudget(**to_dict(self.link))

    def requirement_limits(self) -> Requirements:
        """The requirements as :class:`pysim.results.Requirements`."""
        r = self.requirements
        return Requirements(r.uplink_jitter_urad, r.downlink_inertial_jitter_urad)


# --------------------------------------------------------------------------------------------------
# TOML -> dataclasses, with errors that name the key
# --------------------------------------------------------------------------------------------------

def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        return f"array of {_type_name(args[0])}" if args else "array"
    if dataclasses.is_dataclass(tp):
        return "table"
    return {float: "number", int: "integer", bool: "true or false", str: "string"}.get(tp, str(tp))


def _convert(value: Any, tp: Any, meta: dict, where: str) -> Any:
    """Check one TOML value against a field's type and range; return it as the field's type."""
    def fail(expected: str) -> typing.NoReturn:
        raise ScenarioError(f"{where} = {value!r}: expected {expected}")

    origin = typing.get_origin(tp)
    if tp is bool:
        if not isinstance(value, bool):
            fail("true or false")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            fail("an integer" + _range_text(meta))
        if meta.get("choices") and value not in meta["choices"]:
            fail("one of " + ", ".join(repr(c) for c in meta["choices"]))
        _check_range(value, meta, fail)
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail("a number" + _range_text(meta))
        if not math.isfinite(value):
            fail("a finite number" + _range_text(meta))
        _check_range(value, meta, fail)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            fail("a string")
        choices = meta.get("choices")
        if choices and value not in choices:
            fail("one of " + ", ".join(repr(c) for c in choices))
        return value
    if origin in (list, tuple):
        (elem,) = typing.get_args(tp)[:1] or (Any,)
        n = meta.get("length")
        if not isinstance(value, list):
            fail(f"an array of {n or 'some'} {_type_name(elem)}s")
        if n is not None and len(value) != n:
            fail(f"an array of {n} {_type_name(elem)}s, got {len(value)}")
        out = [_convert(v, elem, meta, f"{where}[{i}]") for i, v in enumerate(value)]
        return tuple(out) if origin is tuple else out
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            fail("a table")
        return _build(tp, value, where)
    if tp is Any:
        return value
    fail(_type_name(tp))


def _range_text(meta: dict) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is None and hi is None:
        return ""
    left = "(" if meta.get("lo_open") else "["
    right = ")" if meta.get("hi_open") else "]"
    return f" in {left}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{right}"


def _check_range(value: float, meta: dict, fail) -> None:
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (value < lo or (meta.get("lo_open") and value == lo)):
        fail("a value" + _range_text(meta))
    if hi is not None and (value > hi or (meta.get("hi_open") and value == hi)):
        fail("a value" + _range_text(meta))


def _build(cls: type, table: dict, where: str) -> Any:
    """Instance of dataclass ``cls`` from a TOML table; keys missing from the table keep their defaults."""
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    prefix = f"{where}." if where else ""
    unknown = [k for k in table if k not in fields]
    if unknown:
        raise ScenarioError(f"{prefix}{unknown[0]}: unknown key (expected one of {', '.join(fields)})")
    kwargs = {}
    for name, f in fields.items():
        if name not in table:
            continue
        builder = f.metadata.get("builder")
        if builder is None:
            kwargs[name] = _convert(table[name], hints[name], dict(f.metadata), f"{prefix}{name}")
            continue
        # A table owned by another package (the flight software's ControlConfig): its own checks,
        # whose messages already name the key path.
        try:
            kwargs[name] = builder(table[name], f"{prefix}{name}")
        except ValueError as e:
            raise ScenarioError(str(e)) from None
    return cls(**kwargs)


def _control_config_class() -> type | None:
    """The flight software's ControlConfig, when pysim.control is available."""
    try:
        from . import control
    except ImportError:
        return None
    return getattr(control, "ControlConfig", None)


def scenario_from_dict(data: dict, source: str = "<dict>") -> Scenario:
    """Build and check a :class:`Scenario` from a parsed TOML document.

    Raises
    ------
    ScenarioError
        Naming ``source``, the key path, the value and what was expected.
    """
    try:
        sc = _build(Scenario, data, "")
        sc.source = source
        _check_consistency(sc, Path(source).parent if source[:1] != "<" else Path.cwd())
    except ScenarioError as e:
        raise ScenarioError(f"{source}: {e}") from None
    return sc


def _check_consistency(sc: Scenario, base: Path) -> None:
    """Checks that involve more than one key, or the file system."""
    h = sc.rates.h_s
    try:  # the controllers' frequencies against the rates they run at
        _control_validate(sc.control, h=h, steps_per_frame=sc.rates.steps_per_frame, prefix="control")
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    steps = sc.duration_s / h
    if abs(steps - round(steps)) > 1e-6 * max(1.0, steps) or round(steps) < 1:
        raise ScenarioError(f"duration_s = {sc.duration_s!r}: expected a whole number of steps of "
                            f"rates.h_s = {h!r} (duration_s / h_s = {steps!r})")
    for key, cases in (("disturbance.case", DISTURBANCE_CASES), ("scintillation.case", SCINTILLATION_CASES)):
        section, _ = key.split(".")
        case = getattr(sc, section).case
        if case in cases:
            continue
        path = Path(case) if Path(case).is_absolute() else base / case
        if not path.is_file():
            raise ScenarioError(f"{key} = {case!r}: expected one of {', '.join(cases)} or an existing file "
                                f"(looked for {path})")
        getattr(sc, section).case = str(path)
    bg = sc.detector.background_file
    if bg:
        path = Path(bg) if Path(bg).is_absolute() else base / bg
        if not path.is_file():
            raise ScenarioError(f"detector.background_file = {bg!r}: expected an existing file (looked for {path})")
        sc.detector.background_file = str(path)


def builtin_names() -> list[str]:
    """Names of the built-in scenarios (pysim/scenarios/*.toml)."""
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Load a built-in scenario by name, or a TOML file by path, and check every value.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (``pysim scenarios`` lists them) or a path to a ``.toml`` file.

    Returns
    -------
    Scenario

    Raises
    ------
    ScenarioError
        The file is missing or unreadable, is not valid TOML, or has an unknown key, a wrong type or an
        out-of-range value; the message names the file and the key.
    """
    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix == ".toml" or path.is_file() or "/" in text or "\\" in text):
        if text not in builtin_names():
            raise ScenarioError(f"scenario {text!r}: expected a built-in name "
                                f"({', '.join(builtin_names())}) or a path to a .toml file")
        path = BUILTIN_DIR / f"{text}.toml"
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise ScenarioError(f"{path}: cannot read the scenario file ({e.strerror or e})") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ScenarioError(f"{path}: not a valid TOML file ({e})") from None
    return scenario_from_dict(data, str(path))


def with_overrides(sc: Scenario, seed: int | None = None, duration: float | None = None) -> Scenario:
    """Copy of ``sc`` with the seed and/or duration replaced, checked like a file's values."""
    data = to_dict(sc)
    where = {}
    if seed is not None:
        data["seed"] = seed
        where["seed"] = "--seed"
    if duration is not None:
        data["duration_s"] = duration
        where["duration_s"] = "--duration"
    try:
        out = _build(Scenario, data, "")
        out.source = sc.source
        _check_consistency(out, Path(sc.source).parent if sc.source[:1] != "<" else Path.cwd())
    except ScenarioError as e:
        msg = str(e)
        for key, opt in where.items():
            if msg.startswith(key):
                msg = f"{opt} ({msg})"
        raise ScenarioError(msg) from None
    return out


def to_dict(obj: Any) -> Any:
    """The scenario (or one of its tables) as plain TOML-ready data."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.metadata.get("internal")}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    return obj


def to_toml(sc: Scenario) -> str:
    """TOML text holding every key of ``sc``, with each key's unit and meaning as a comment."""
    lines: list[str] = []

    def emit_table(obj: Any, name: str) -> None:
        fields = [f for f in dataclasses.fields(obj) if not f.metadata.get("internal")]
        scalars = [f for f in fields if not dataclasses.is_dataclass(getattr(obj, f.name))]
        tables = [f for f in fields if dataclasses.is_dataclass(getattr(obj, f.name))]
        if name and scalars:
            lines.append(f"\n[{name}]")
        for f in scalars:
            v = getattr(obj, f.name)
            doc = f.metadata.get("doc", "")
            unit = f.metadata.get("unit", "-")
            lines.append(f"{f.name} = {_toml_value(v)}" + (f"  # [{unit}] {doc}" if doc else ""))
        for f in tables:
            emit_table(getattr(obj, f.name), f"{name}.{f.name}" if name else f.name)

    emit_table(sc, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("inf" if v > 0 else "-inf") if not math.isnan(v) else "nan"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    return str(v)


def run(scenario: str | Path | Scenario, seed: int | None = None, duration: float | None = None,
        progress: typing.Callable[[int, int], None] | None = None) -> Result:
    """Run a closed-loop scenario and return its :class:`~pysim.results.Result`.

    Parameters
    ----------
    scenario : str, Path or Scenario
        A built-in name, a TOML path or a loaded :class:`Scenario`.
    seed : int, optional
        Replaces the scenario's seed.
    duration : float, optional
        [s] replaces the scenario's duration.
    progress : callable(k, n), optional
        Called now and then with the step reached and the number of steps.

    Returns
    -------
    Result
        ``.summary`` is the dict of summary.json, ``.dataset`` the Dataset of timeseries.nc.

    Raises
    ------
    ScenarioError
        Bad scenario or override, or a bad value in a user's data file (read before the first step).
    pysim.master.SimulationError
        An FMU failed; its ``.result`` holds the partial time series and the FMU's log.
    """
    from .master import CoSimulation

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if seed is not None or duration is not None:
        sc = with_overrides(sc, seed, duration)
    with CoSimulation() as sim:
        return sim.run(sc, progress=progress)


def keys_markdown() -> str:
    """Markdown table of every scenario key outside [control.*]: unit, accepted values, default, meaning.

    docs/master.md carries this table (the [control.*] keys are in docs/control.md).
    """
    rows = ["| key | unit | accepted | default | meaning |", "|---|---|---|---|---|"]

    def walk(obj, prefix=""):
        for f in dataclasses.fields(obj):
            if f.metadata.get("internal") or f.name == "control":
                continue
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v):
                walk(v, f"{prefix}{f.name}.")
                continue
            m = f.metadata
            if m.get("choices"):
                accepted = ", ".join(_toml_value(c) for c in m["choices"])
            elif isinstance(v, bool):
                accepted = "true, false"
            elif isinstance(v, str):
                accepted = "string"
            else:
                accepted = _range_text(m).replace(" in ", "", 1) or "-"
                if m.get("length"):
                    accepted = f"{m['length']} values, each {accepted}"
            rows.append(f"| `{prefix}{f.name}` | {m.get('unit', '-')} | {accepted} | `{_toml_value(v)}` | "
                        f"{m.get('doc', '')} |")

    walk(Scenario())
    return "\n".join(rows)


_BUILTIN_HEADER = """\
# Built-in scenario '{name}': every parameter of the run (docs/master.md lists the keys).
# link.power_per_beam_w = 5 W is an assumption (the paper gives no beacon power): it puts the
# centroid noise at the paper's Figure 6b level, 0.038 urad^2/Hz (docs/master.md).
"""


def write_builtins(control_defaults: bool = True) -> list[Path]:
    """Rewrite the built-in scenario files with every key, keeping their values.

    Parameters
    ----------
    control_defaults : bool
        Take the [control.*] values from the current ``ControlConfig`` defaults (the flight software's
        design, which its developers tune) instead of the files' values.

    Returns
    -------
    list of Path
        The files written.
    """
    written = []
    for name in builtin_names():
        path = BUILTIN_DIR / f"{name}.toml"
        data = tomllib.loads(path.read_text())
        if control_defaults:
            data.pop("control", None)
        sc = scenario_from_dict(data, str(path))
        # keep the case names as written (loading resolves files to absolute paths)
        sc.disturbance.case = data.get("disturbance", {}).get("case", sc.disturbance.case)
        sc.scintillation.case = data.get("scintillation", {}).get("case", sc.scintillation.case)
        sc.detector.background_file = data.get("detector", {}).get("background_file", "")
        # The estimator's disturbance model must be the run's own (docs/estimation.md: a wrong one hurts).
        from .environment import DISTURBANCE_CASES

        if control_defaults and sc.disturbance.case in DISTURBANCE_CASES:
            sc.control.estimator.disturbance_case = sc.disturbance.case
        path.write_text(_BUILTIN_HEADER.format(name=name) + to_toml(sc))
        written.append(path)
    return written


if __name__ == "__main__":  # maintenance: python -m pysim.scenario --write-builtins [--keep-control]
    import sys

    if "--write-builtins" not in sys.argv:
        sys.exit("usage: python -m pysim.scenario --write-builtins [--keep-control]")
    for p in write_builtins(control_defaults="--keep-control" not in sys.argv):
        print(p)
