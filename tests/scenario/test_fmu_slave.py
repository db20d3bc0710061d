"""The co-simulation's FMU driver (pysim.cosim.slave) on the glue's test oscillator: buffers, reset between runs, captured logs."""
from __future__ import annotations

import math

import numpy as np
import pytest
from fmu_support import glue_test_fmu

from pysim.cosim import FmuError, FmuSlave


@pytest.fixture
def slave():
    s = FmuSlave(glue_test_fmu(2), "osc")
    yield s
    s.close()


def _run(s: FmuSlave, steps: int, h: float, zeta: float = 0.1):
    s.start(0.0, {"omega": 6.0, "zeta": zeta, "x0": 1.0})
    u = s.group(s.expand("u", 2), "float")
    gain = s.group(s.expand("gain", 2), "int")
    out = s.group(["x"], "float")
    u.values[:] = (0.0, 0.0)
    u.set()
    gain.values[:] = (1, 0)
    gain.set()
    s.end_init()
    xs = []
    for k in range(steps):
        s.do_step(k * h, h)
        xs.append(out.get()[0])
    return np.array(xs)


def test_group_io_matches_the_exact_oscillator_and_reset_repeats_it(slave):
    h, n = 1e-2, 200
    x = _run(slave, n, h)
    # free damped oscillation from x0 = 1 (the model's exact discrete solution)
    w, z = 6.0, 0.1
    wd, a = w * math.sqrt(1 - z * z), z * w
    t = (np.arange(n) + 1) * h
    exact = np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
    np.testing.assert_allclose(x, exact, rtol=0, atol=1e-12)
    # Monte Carlo path: the same instance, reset, gives the same run bit for bit
    again = _run(slave, n, h)
    np.testing.assert_array_equal(x, again)


def test_an_fmu_error_carries_the_fmu_log_message(slave):
    with pytest.raises(FmuError) as err:
        _run(slave, 1, 1e-2, zeta=2.0)
    msg = str(err.value)
    assert "fmi2ExitInitializationMode" in msg
    assert "zeta = 2, expected < 1" in msg
    # after the error the instance can be reset and used again
    assert _run(slave, 3, 1e-2).shape == (3,)


def test_a_bad_step_time_is_reported_with_the_time(slave):
    _run(slave, 2, 1e-2)
    with pytest.raises(FmuError) as err:
        slave.do_step(5.0, 1e-2)
    assert "at t = 5.000000 s" in str(err.value)
    assert "expected" in str(err.value)


def test_logs_of_two_instances_do_not_mix():
    a, b = FmuSlave(glue_test_fmu(2), "a"), FmuSlave(glue_test_fmu(2), "b")
    try:
        _run(a, 2, 1e-2)
        with pytest.raises(FmuError):
            _run(b, 1, 1e-2, zeta=3.0)
        assert any("zeta = 3" in m for _, m in b.log)
        assert not any("zeta" in m for _, m in a.log)
    finally:
        a.close()
        b.close()


def test_unknown_variables_are_named(slave):
    with pytest.raises(KeyError, match="no variable 'nope'"):
        slave.group(["nope"], "float")
    with pytest.raises(TypeError, match="gain\\[1\\] is Integer, expected a float variable"):
        slave.group(["gain[1]"], "float")


def test_making_and_closing_co_simulations_does_not_grow_the_process():
    # Each load of an FMU binary used to keep ~80 kB (the static C++ runtime's exception pool), so a
    # process that made and closed co-simulations grew by ~160 kB per cycle; the binaries now stay loaded.
    import gc
    import os

    from pysim.cosim import CoSimulation

    def rss_kb() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1024

    for _ in range(5):
        CoSimulation().close()
    gc.collect()
    before = rss_kb()
    cycles = 100
    for _ in range(cycles):
        CoSimulation().close()
    gc.collect()
    per_cycle = (rss_kb() - before) / cycles
    assert per_cycle < 20.0, f"{per_cycle:.1f} kB per cycle"  # the leak was ~160 kB per cycle
