"""The master algorithm: fixed-step co-simulation of the plant and detector FMUs with the flight software.

Split as libcosim's is (STYLE.md): :class:`FmuSlave` drives one FMU through fmpy's low-level FMI 2 API
with preallocated buffers, :class:`CoSimulation` is the stepping algorithm, :class:`~pysim.results.Recorder`
observes, and the scenario events come from the flight software's ``Commands.events``.

Order within step k, [t_k, t_k+1], t_k = t0 + k h (docs/master.md):

1. the flight software steps with the plant outputs at t_k and, if one is due, the detector frame that
   completed at t_k-1 (one step of processing latency, as hardware would have);
2. the row of step k is recorded (state at t_k, the commands of step k);
3. the plant gets the environment at t_k (basebody q, w, dw) and the commands, and steps to t_k+1;
4. the plant's optics outputs at t_k+1, the uplink flux at t_k+1 and the downlink flux (0 while the
   laser is off) go to the detector; a new window layout is applied only when an integration starts;
5. the detector steps; if a frame completed, its counters are read for step k+2.
"""
from __future__ import annotations

import ctypes
import math
import shutil
import time as _time
import weakref
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from fmpy.fmi2 import fmi2CallbackLoggerTYPE

from .results import Recorder, Result, summarize

# FMU status codes (FMI 2.0)
_STATUS = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]


class SimulationError(RuntimeError):
    """The simulation failed (an FMU returned an error status).

    Attributes
    ----------
    result : pysim.results.Result or None
        The partial run: the time series up to the failure and a summary with ``status = "failed"``.
    """

    def __init__(self, message: str, result: Result | None = None):
        super().__init__(message)
        self.result = result


# --------------------------------------------------------------------------------------------------
# One FMU
# --------------------------------------------------------------------------------------------------

def _log_message(env, instance_name, status, category, message):
    # One constant callback for all instances: the componentEnvironment pointer is the instance's
    # own log list, so the messages of parallel instances never mix (no global mutable state).
    text = message.decode("utf-8", "replace") if message else ""
    if env:
        # env points at the instance's py_object cell, which holds its log list
        ctypes.cast(env, ctypes.POINTER(ctypes.py_object)).contents.value.append((int(status), text))
    else:  # an FMU instantiated elsewhere with fmpy's default callbacks (no environment pointer)
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        print(f"[{label}] {text}")


#: The ctypes callback object: made once, never changed (it must outlive every instance using it).
_LOGGER = fmi2CallbackLoggerTYPE(_log_message)


def _claim_logger_proxy() -> None:
    """Point fmpy's native logger proxy (one per process) back at :func:`_log_message`.

    The proxy keeps the last Python logger registered with it; another fmpy user in the same process
    (a test driver, fmpy.simulate_fmu) may have replaced ours since our instances were created.
    """
    from fmpy.fmi2 import fmi2CallbackFunctions
    from fmpy.logging import addLoggerProxy

    scratch = fmi2CallbackFunctions()
    scratch.logger = _LOGGER
    addLoggerProxy(ctypes.byref(scratch))


def _fmi2_functions(dll) -> dict[str, Any]:
    """The FMI 2 co-simulation functions the master calls, with their C signatures (fmi2Functions.h)."""
    from ctypes import POINTER, c_char_p, c_double, c_int, c_size_t, c_uint, c_void_p

    comp, vr = c_void_p, POINTER(c_uint)
    signatures = {
        "fmi2Reset": (comp,),
        "fmi2SetupExperiment": (comp, c_int, c_double, c_double, c_int, c_double),
        "fmi2EnterInitializationMode": (comp,),
        "fmi2ExitInitializationMode": (comp,),
        "fmi2SetReal": (comp, vr, c_size_t, POINTER(c_double)),
        "fmi2GetReal": (comp, vr, c_size_t, POINTER(c_double)),
        "fmi2SetInteger": (comp, vr, c_size_t, POINTER(c_int)),
        "fmi2GetInteger": (comp, vr, c_size_t, POINTER(c_int)),
        "fmi2SetString": (comp, vr, c_size_t, POINTER(c_char_p)),
        "fmi2DoStep": (comp, c_double, c_double, c_int),
    }
    out = {}
    for name, argtypes in signatures.items():
        fn = getattr(dll, name)
        fn.argtypes, fn.restype = list(argtypes), c_int
        out[name] = fn
    return out


class FmuSlave:
    """An FMI 2.0 co-simulation FMU instantiated once and reset between runs.

    Parameters
    ----------
    path : path-like
        The .fmu file.
    instance_name : str
        Instance name given to the FMU (appears in its log messages).
    """

    def __init__(self, path: str | Path, instance_name: str):
        import fmpy
        from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions
        from fmpy.logging import addLoggerProxy

        self.path = Path(path)
        self.name = instance_name
        self.md = fmpy.read_model_description(str(self.path))
        if self.md.coSimulation is None:
            raise ValueError(f"{self.path}: not a co-simulation FMU")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._unzip = fmpy.extract(str(self.path))
        self._finalizer = weakref.finalize(self, shutil.rmtree, self._unzip, True)
        self.log: list[tuple[int, str]] = []
        self._log_ref = ctypes.py_object(self.log)  # kept alive as long as the instance
        cb = fmi2CallbackFunctions()
        cb.logger = _LOGGER
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        cb.componentEnvironment = ctypes.cast(ctypes.pointer(self._log_ref), ctypes.c_void_p).value
        # fmpy's native proxy formats the printf-style message; it forwards to _log_message.
        addLoggerProxy(ctypes.byref(cb))
        self._callbacks = cb
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self._unzip,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        try:
            self.fmu.instantiate(callbacks=cb, loggingOn=False)
        except Exception as e:  # fmpy raises a bare Exception; add what the FMU logged
            self._finalizer()
            raise FmuError(f"{instance_name} ({self.path.name}): fmi2Instantiate failed ({e})",
                           self.log_text()) from None
        self.component = self.fmu.component
        self.used = False
        # The FMI functions of the loaded binary, called directly (fmpy's Python wrappers would only add
        # a status check without the FMU's log, and their cost, to every call).
        f = self._raw = _fmi2_functions(self.fmu.dll)
        self._set_real, self._get_real = f["fmi2SetReal"], f["fmi2GetReal"]
        self._set_int, self._get_int = f["fmi2SetInteger"], f["fmi2GetInteger"]
        # Group handles Real and Integer; String parameters go through call("fmi2SetString").
        self._do_step = f["fmi2DoStep"]

    # -- variables ---------------------------------------------------------------------------------
    def expand(self, base: str, n: int | None = None) -> list[str]:
        """``base[1]..base[n]`` (n from the model description when None), or ``[base]`` for a scalar."""
        if base in self.variables:
            return [base]
        names = []
        k = 1
        while f"{base}[{k}]" in self.variables and (n is None or k <= n):
            names.append(f"{base}[{k}]")
            k += 1
        if not names or (n is not None and len(names) != n):
            raise KeyError(f"{self.path.name}: no variable {base!r}"
                           + (f" with {n} elements" if n else "") + " in modelDescription.xml")
        return names

    def group(self, names: Sequence[str], kind: str) -> "Group":
        """A preallocated buffer with the value references of ``names`` (kind 'Real' or 'Integer')."""
        for n in names:
            if n not in self.variables:
                raise KeyError(f"{self.path.name}: no variable {n!r} in modelDescription.xml")
            if self.variables[n].type != kind:
                raise TypeError(f"{self.path.name}: {n} is {self.variables[n].type}, expected {kind}")
        return Group(self, names, kind)

    # -- lifecycle ---------------------------------------------------------------------------------
    def start(self, t0: float, parameters: dict[str, Any]) -> None:
        """Reset if used before, set up the experiment at ``t0`` and set parameters; leaves the FMU in
        initialization mode (set the initial inputs, then :meth:`end_init`)."""
        self.log.clear()
        _claim_logger_proxy()
        if self.used:
            self.call("fmi2Reset")
        self.used = True
        self.call("fmi2SetupExperiment", 0, 0.0, t0, 0, 0.0)
        unknown = [k for k in parameters if k not in self.variables]
        if unknown:
            raise KeyError(f"{self.path.name}: no parameter {unknown[0]!r} in modelDescription.xml")
        kinds = {k: self.variables[k].type for k in parameters}
        reals = {k: v for k, v in parameters.items() if kinds[k] == "Real"}
        ints = {k: v for k, v in parameters.items() if kinds[k] in ("Integer", "Enumeration")}
        strings = {k: v for k, v in parameters.items() if kinds[k] == "String"}
        other = set(parameters) - set(reals) - set(ints) - set(strings)
        if other:
            raise TypeError(f"{self.path.name}: parameters {sorted(other)} are not Real, Integer or String")
        for values, kind in ((reals, "Real"), (ints, "Integer")):
            if values:
                g = self.group(list(values), kind)
                g.values[:] = list(values.values())
                g.set()
        if strings:
            vr = (ctypes.c_uint * len(strings))(*[self.variables[k].valueReference for k in strings])
            val = (ctypes.c_char_p * len(strings))(*[str(v).encode("utf-8") for v in strings.values()])
            self.call("fmi2SetString", vr, len(strings), val)
        self.call("fmi2EnterInitializationMode")

    def end_init(self) -> None:
        self.call("fmi2ExitInitializationMode")

    def do_step(self, t: float, h: float) -> None:
        status = self._do_step(self.component, t, h, 1)
        if status > 1:
            self.fail("fmi2DoStep", status, t)

    def call(self, function: str, *args) -> None:
        """Call an FMI 2 function on this instance (raw ctypes: fmpy's wrappers would raise without
        the FMU's log); Error or Fatal raises :class:`FmuError` with the log."""
        status = self._raw[function](self.component, *args)
        if status > 1:
            self.fail(function, status)

    def fail(self, function: str, status: int, t: float | None = None) -> None:
        where = f" at t = {t:.6f} s" if t is not None else ""
        label = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        raise FmuError(f"{self.name} ({self.path.name}): {function}{where} returned {label}", self.log_text())

    def log_text(self) -> str:
        """The FMU's warning and error messages of this run, one per line."""
        return "\n".join(f"  [{_STATUS[s] if s < len(_STATUS) else s}] {m}" for s, m in self.log if s > 0)

    def close(self) -> None:
        """Free the instance and delete the extracted files."""
        if self.component is not None:
            try:
                self.fmu.freeInstance()
            finally:
                self.component = None
                self._finalizer()


class FmuError(RuntimeError):
    """An FMI call returned Error or Fatal; ``log`` holds the FMU's messages."""

    def __init__(self, message: str, log: str):
        super().__init__(message + (":\n" + log if log else " (the FMU logged no message)"))
        self.log = log


class Group:
    """Value references and a numpy buffer for one batch of FMI get/set calls, allocated once."""

    def __init__(self, slave: FmuSlave, names: Sequence[str], kind: str):
        self.names = list(names)
        n = len(self.names)
        self.n = n
        self.vr = (ctypes.c_uint * n)(*[slave.variables[v].valueReference for v in self.names])
        dtype = np.float64 if kind == "Real" else np.int32
        ctype = ctypes.c_double if kind == "Real" else ctypes.c_int
        self.values = np.zeros(n, dtype)
        self._ptr = self.values.ctypes.data_as(ctypes.POINTER(ctype))
        self._slave = slave
        self._comp = slave.component
        self._setf = slave._set_real if kind == "Real" else slave._set_int
        self._getf = slave._get_real if kind == "Real" else slave._get_int
        self._fn = "fmi2SetReal" if kind == "Real" else "fmi2SetInteger"

    def set(self) -> None:
        """Send :attr:`values` to the FMU."""
        s = self._setf(self._comp, self.vr, self.n, self._ptr)
        if s > 1:
            self._slave.fail(self._fn, s)

    def get(self) -> np.ndarray:
        """Read the FMU's values into :attr:`values` (and return it)."""
        s = self._getf(self._comp, self.vr, self.n, self._ptr)
        if s > 1:
            self._slave.fail(self._fn.replace("Set", "Get"), s)
        return self.values


# --------------------------------------------------------------------------------------------------
# The co-simulation
# --------------------------------------------------------------------------------------------------

def _seeds(master_seed: int) -> dict[str, int]:
    """Independent 31-bit seeds for every random stream, derived from the scenario's one seed."""
    names = ("disturbance", "scintillation", "plant", "detector", "initial_error")
    ss = np.random.SeedSequence(int(master_seed))
    return {n: int(c.generate_state(1, np.uint32)[0] & 0x7FFFFFFF) for n, c in zip(names, ss.spawn(len(names)))}


def uplink_direction_for_error(error_px: Sequence[float]) -> np.ndarray:
    """Inertial uplink direction that puts the spot at (64, 64) + error with every attitude at identity.

    Eqs. 7-10: x = 64 - K_OS theta_AZ, y = 64 - K_OS theta_EL, theta_AZ = atan2(i_x, i_y),
    theta_EL = atan2(i_z, sqrt(i_x^2 + i_y^2)), boresight +y of PF.
    """
    from .results import K_OS

    az = -float(error_px[0]) / K_OS
    el = -float(error_px[1]) / K_OS
    return np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])


class CoSimulation:
    """The two FMUs, instantiated once, and the stepping algorithm.

    Use as a context manager; :meth:`run` may be called repeatedly (Monte Carlo): the FMUs are reset
    between runs, never re-instantiated.

    Parameters
    ----------
    plant_fmu, detector_fmu : path-like, optional
        FMU files; default ``pysim.fmu_path("TransceiverPlant")`` and ``"PhotonCountingDetector"``.
    """

    def __init__(self, plant_fmu: str | Path | None = None, detector_fmu: str | Path | None = None):
        from . import fmu_path

        self.plant = FmuSlave(plant_fmu or fmu_path("TransceiverPlant"), "plant")
        try:
            self.detector = FmuSlave(detector_fmu or fmu_path("PhotonCountingDetector"), "detector")
        except BaseException:
            self.plant.close()
            raise
        p, d = self.plant, self.detector
        self._p_in = p.group(p.expand("basebody.q", 4) + p.expand("basebody.w", 3) + p.expand("basebody.dw", 3)
                             + p.expand("gimbal.tau", 2) + p.expand("voicecoil.f", 6) + p.expand("fsm.tau", 2),
                             "Real")
        self._p_out = p.group(p.expand("gimbal.angle", 2) + p.expand("gimbal.rate", 2) + p.expand("lvdt.s", 6)
                              + ["uplink.x", "uplink.y", "downlink.x", "downlink.y", "downlink.az", "downlink.el"],
                              "Real")
        self._d_in = d.group(["uplink.x", "uplink.y", "uplink.flux", "downlink.x", "downlink.y", "downlink.flux"],
                             "Real")
        self._d_win = d.group(d.expand("window.x0", 64) + d.expand("window.y0", 64), "Integer")
        self._d_frame = d.group(["frame"], "Integer")
        self._d_counts = d.group(d.expand("U", 1024) + d.expand("V", 1024) + d.expand("S", 1024), "Real")

    def __enter__(self) -> "CoSimulation":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free both FMU instances."""
        self.plant.close()
        self.detector.close()

    # -- pieces a benchmark or test may replace ----------------------------------------------------
    def make_processing(self, scenario):
        """The detector processing object handed to the flight software."""
        from .control import DetectorProcessing

        return DetectorProcessing(scenario.processing, scenario.rates.h_s * scenario.rates.steps_per_frame)

    def make_flight_software(self, scenario, processing):
        """The flight software (pysim.control.FlightSoftware) for ``scenario``."""
        from . import environment as env
        from .control import FlightSoftware

        K_pose, K_vcf = plant_matrices(scenario)
        est = scenario.control.estimator
        psd = (None if scenario.control.uplink.estimator == "none"
               else lambda f: env.disturbance_psd(est.disturbance_case, f, scale=est.disturbance_scale))
        return FlightSoftware(scenario.control, K_pose, K_vcf, scenario.rates.h_s,
                              scenario.rates.steps_per_frame, processing, disturbance_psd=psd)

    # -- one run -----------------------------------------------------------------------------------
    def run(self, sc, progress: Callable[[int, int], None] | None = None) -> Result:
        """Run scenario ``sc`` (a loaded :class:`pysim.scenario.Scenario`); see the module docstring.

        Raises
        ------
        SimulationError
            An FMU failed; ``.result`` holds the partial time series.
        """
        from . import environment as env
        from .control import Frame

        h = sc.rates.h_s
        spf = sc.rates.steps_per_frame
        n = sc.n_steps
        t0 = 0.0
        seeds = _seeds(sc.seed)
        t = t0 + np.arange(n + 1) * h  # integer steps, never accumulated

        # Environment, vectorised up front, linearly interpolated to the steps. The records run past
        # t_n by a margin so that the slowest case (1 Hz) brackets every step.
        span = n * h + 2.0
        scn = sc.scintillation
        try:
            where = "disturbance.case"
            dist = env.disturbance(sc.disturbance.case, span, seeds["disturbance"], scale=sc.disturbance.scale)
            q_k, w_k, dw_k = env.interpolate_attitude(dist, t)
            where = "scintillation.case"
            scint = env.scintillation(scn.case, span, seeds["scintillation"], link=sc.link_budget(),
                                      wind_speed_m_s=scn.wind_speed_m_s, zenith_deg=scn.zenith_deg,
                                      distribution=scn.distribution, n_beams=scn.n_beams)
            flux_k = env.interpolate_flux(scint, t)
        except ValueError as e:  # a user's data file (DataFileError names its line) or a record too short
            from .scenario import ScenarioError

            case = getattr(sc, where.split(".")[0]).case
            raise ScenarioError(f"{sc.source}: {where} = {case!r}: {e}") from None

        err_px = (np.random.default_rng(seeds["initial_error"]).normal(0.0, sc.initial_error.sigma_px, 2)
                  + np.asarray(sc.initial_error.offset_px))
        direction = uplink_direction_for_error(err_px)
        det = sc.detector
        plant_params = {"seed": seeds["plant"], "lvdt.noise_density": sc.plant.lvdt_noise_density}
        plant_params.update(zip(self.plant.expand("uplink.direction", 3), direction))
        det_params = {
            "seed": seeds["detector"], "steps_per_frame": spf, "slot_time": det.slot_time_s,
            "counter_offset": det.counter_offset, "background.flux": det.background_flux,
            "uplink.sigma": det.uplink_sigma_px, "downlink.sigma": det.downlink_sigma_px,
            "earth.diameter": det.earth_diameter_px, "earth.flux": det.earth_flux,
            "earth.phase": det.earth_phase, "earth.bright_limb_angle": det.earth_bright_limb_angle,
            "background.file": det.background_file,
        }
        det_params.update(zip(self.detector.expand("earth.offset", 2), det.earth_offset_px))

        processing = self.make_processing(sc)
        fsw = self.make_flight_software(sc, processing)
        fsw.reset()

        rec = Recorder(n)
        # Known before the loop: the environment's part of the record.
        rec.uplink_flux[:] = flux_k[:n]
        rec.basebody_angle[:] = 2.0 * q_k[:n, :3] * np.where(q_k[:n, 3:4] < 0, -1.0, 1.0)
        events: list[tuple[int, str]] = []
        attrs = {
            "scenario": sc.name, "seed": int(sc.seed), "h_s": h, "steps_per_frame": spf, "t0_s": t0,
            "settle_s": sc.analysis.settle_s, "psd_nperseg": sc.analysis.psd_nperseg,
            "initial_error_px": [float(e) for e in err_px],
            "disturbance_case": sc.disturbance.case, "scintillation_case": sc.scintillation.case,
        }
        p_in, p_out, d_in, d_win, d_frame, d_counts = (self._p_in, self._p_out, self._d_in, self._d_win,
                                                       self._d_frame, self._d_counts)
        pin, pout, din, dwin = p_in.values, p_out.values, d_in.values, d_win.values
        counts = d_counts.values
        dl_flux = float(det.downlink_flux)
        layouts: dict[str, list[int]] = {}
        k = 0
        wall0 = _time.perf_counter()
        try:
            # Initialisation at t0: parameters, initial inputs, outputs at t0.
            self.plant.start(t0, plant_params)
            pin[:] = 0.0
            pin[0:4], pin[4:7], pin[7:10] = q_k[0], w_k[0], dw_k[0]
            p_in.set()
            self.plant.end_init()
            p_out.get()
            self.detector.start(t0, det_params)
            din[:] = (pout[10], pout[11], flux_k[0], pout[12], pout[13], 0.0)
            d_in.set()
            dwin[:] = -1  # no window read until the flight software lays them out
            d_win.set()
            self.detector.end_init()
            last_frame = int(d_frame.get()[0])

            frame_due = -1
            pending = None
            pending_number = 0
            # Two preallocated frames, alternately filled: with one step per frame a frame is read
            # before the previous one has been handed over.
            frames = (Frame(), Frame())
            n_read = 0
            latched_mode = 1
            n_events = 0
            progress_every = max(1, n // 200)
            # Views and rows made once: the loop only copies into them.
            lvdt, g_angle, g_rate, optics = pout[4:10], pout[0:2], pout[2:4], pout[10:16]
            pin_env, pin_g, pin_v, pin_f = pin[0:10], pin[10:12], pin[12:18], pin[18:20]
            din_up, din_dn, pout_up, pout_dn = din[0:2], din[3:5], pout[10:12], pout[12:14]
            env_in = np.ascontiguousarray(np.concatenate([q_k, w_k, dw_k], axis=1))
            copyto = np.copyto
            for k in range(n):
                tk = t[k]
                # 1. flight software: plant outputs at t_k, the frame completed at t_k-1
                fr = pending if k == frame_due else None
                cmd = fsw.step(k, lvdt, g_angle, g_rate, fr)
                # 2. record the state at t_k; the frame-rate outputs change only when a frame arrives
                #    (pysim.control), so they are written then and held by Recorder.fill_forward
                optics_row = rec.optics[k]
                copyto(optics_row, optics)
                if fr is not None or k == 0:
                    rec.sampled[k] = True
                    rec.mode[k] = cmd.mode
                    rec.uplink_valid[k] = cmd.uplink_valid
                    rec.downlink_on[k] = cmd.downlink_on
                    rec.frame[k] = pending_number if fr is not None else 0
                    rec.uplink_est[k] = cmd.uplink_centroid
                    rec.uplink_ref[k] = cmd.uplink_ref
                    rec.downlink_est[k] = cmd.downlink_centroid
                    rec.downlink_ref[k] = cmd.downlink_ref
                    if len(cmd.events) != n_events:
                        events.extend(cmd.events[n_events:] if len(cmd.events) > n_events else cmd.events)
                        n_events = len(cmd.events)
                    if sc.stop_at_mode3 and cmd.mode == 3:
                        rec.n = k + 1
                        break
                rec.n = k + 1
                # 3. plant over [t_k, t_k+1]
                copyto(pin_env, env_in[k])
                copyto(pin_g, cmd.gimbal_tau)
                copyto(pin_v, cmd.voicecoil_f)
                copyto(pin_f, cmd.fsm_tau)
                p_in.set()
                self.plant.do_step(tk, h)
                p_out.get()
                # 4. detector inputs: spots at t_k+1, windows latched at the start of an integration
                copyto(din_up, pout_up)
                copyto(din_dn, pout_dn)
                din[2] = flux_k[k + 1]
                din[5] = dl_flux if cmd.downlink_on else 0.0
                d_in.set()
                if k % spf == 0:
                    dwin[:64], dwin[64:] = cmd.window_x0, cmd.window_y0
                    latched_mode = cmd.window_mode
                    d_win.set()
                    if cmd.mode not in layouts or cmd.mode == 3:
                        layouts[int(cmd.mode)] = dwin.tolist()
                # 5. detector over [t_k, t_k+1]; an integration ends with step k = m N - 1: its counters
                #    are read now and seen at step k+2
                self.detector.do_step(tk, h)
                if (k + 1) % spf == 0:
                    now = int(d_frame.get()[0])
                    if now != last_frame + 1:
                        raise FmuError(f"detector ({self.detector.path.name}): output frame = {now} after "
                                       f"step {k}, expected {last_frame + 1} (one integration per {spf} steps)",
                                       self.detector.log_text())
                    d_counts.get()
                    pending = frames[n_read % 2]
                    n_read += 1
                    pending.U[:], pending.V[:], pending.S[:] = counts[:1024], counts[1024:2048], counts[2048:]
                    pending.x0[:], pending.y0[:] = dwin[:64], dwin[64:]
                    pending.mode = latched_mode
                    pending_number = now
                    frame_due = k + 2
                    last_frame = now
                if progress is not None and k % progress_every == 0:
                    progress(k, n)
        except FmuError as e:
            wall = _time.perf_counter() - wall0
            message = f"simulation failed at step {k} (t = {t[k]:.6f} s): {e}"
            result = self._result(sc, rec, t0, h, attrs, events, layouts, wall, error=message)
            raise SimulationError(message, result) from None
        wall = _time.perf_counter() - wall0
        if progress is not None:
            progress(rec.n, rec.n)
        return self._result(sc, rec, t0, h, attrs, events, layouts, wall)

    def _result(self, sc, rec, t0, h, attrs, events, layouts, wall, error=None) -> Result:
        ev = [(float(t0 + k * h), str(name)) for k, name in events]
        attrs = dict(attrs, events=[[tt, name] for tt, name in ev], status="failed" if error else "completed",
                     error=error or "")
        for mode, lay in layouts.items():
            attrs[f"windows_mode{mode}_x0"] = lay[:64]
            attrs[f"windows_mode{mode}_y0"] = lay[64:]
        rec.fill_forward()
        ds = rec.to_dataset(t0, h, attrs)
        summary = summarize(ds, scenario=sc.name, seed=sc.seed, wall_time_s=wall, settle_s=sc.analysis.settle_s,
                            requirements=sc.requirement_limits(), psd_nperseg=sc.analysis.psd_nperseg, events=ev)
        summary["status"] = "failed" if error else "completed"
        summary["error"] = error
        summary["events"] = [{"t_s": tt, "name": name} for tt, name in ev]
        return Result(summary=summary, dataset=ds, error=error)


def plant_matrices(scenario) -> tuple[np.ndarray, np.ndarray]:
    """K_pose (eq. 4) and K_vcf (eq. 5) of the plant description, from pysim._core."""
    from . import _core

    plant = _core.transceiver.Plant(_core.transceiver.PlantParams())  # the built-in description, as the FMU
    return np.asarray(plant.K_pose()), np.asarray(plant.K_vcf())
