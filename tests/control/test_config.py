"""ControlConfig validation (pysim.schema and the checks between keys and rates): every field checked against
its type and documented range, errors name the key path, the value and the expectation; the key table of
docs/control.md is the generated one."""
from __future__ import annotations

import dataclasses

import pytest

from pysim import schema
from pysim.control import ControlConfig, ProcessingConfig, config_from_dict, keys_markdown, validate


def test_defaults_are_valid():
    validate(ControlConfig())
    validate(ControlConfig(), h=1e-3, steps_per_frame=10)


@pytest.mark.parametrize("section,key,value,expect", [
    ("uplink", "crossover_hz", -3.0, "control.uplink.crossover_hz = -3.0: expected a number in (0.0, inf]"),
    ("uplink", "crossover_hz", float("nan"), "control.uplink.crossover_hz = nan"),
    ("uplink", "latency_steps", 1.5, "control.uplink.latency_steps = 1.5: expected an integer"),
    ("commander", "and_samples", 0, "control.commander.and_samples = 0: expected an integer in [1, 100]"),
    ("commander", "uplink_target_px", (40.0,), "control.commander.uplink_target_px = [40.0]: expected an array of 2"),
    ("commander", "uplink_target_px", (40.0, 200.0), "in [4.0, 124.0]"),
    ("downlink", "notch", 1, "control.downlink.notch = 1: expected true or false"),
    ("local", "damping_rotation", (0.1, True, 0.1), "control.local.damping_rotation[1] = True"),
    ("gimbal", "phase_margin_deg", 10.0, "in [30.0, 80.0]"),
])
def test_bad_values_name_the_field(section, key, value, expect):
    cfg = ControlConfig()
    sub = dataclasses.replace(getattr(cfg, section), **{key: value})
    bad = dataclasses.replace(cfg, **{section: sub})
    with pytest.raises(ValueError) as exc:
        validate(bad)
    assert expect in str(exc.value)


def test_rate_dependent_checks():
    cfg = ControlConfig()
    pole = cfg.uplink.crossover_hz * cfg.uplink.lead_ratio ** 0.5
    with pytest.raises(ValueError, match=rf"control.uplink.crossover_hz = 3.0 \(its lead pole .* = {pole:g} Hz\): "
                                         r"expected below half the Nyquist frequency of the frame rate, 2.5 Hz"):
        validate(cfg, h=1e-3, steps_per_frame=100)  # 10 Hz frames: the lead pole is beyond
    with pytest.raises(ValueError, match="steps_per_frame = 0"):
        validate(cfg, h=1e-3, steps_per_frame=0)
    with pytest.raises(ValueError, match="h = -0.001"):
        validate(cfg, h=-1e-3, steps_per_frame=10)
    slow = dataclasses.replace(cfg, uplink=dataclasses.replace(cfg.uplink, latency_steps=3))
    with pytest.raises(ValueError, match="control.uplink.latency_steps = 3: expected <= steps_per_frame = 2"):
        validate(slow, h=5e-3, steps_per_frame=2)


def test_relations_between_fields():
    cfg = ControlConfig()
    bad = dataclasses.replace(cfg, downlink=dataclasses.replace(cfg.downlink, integral_zero_hz=5.0))
    with pytest.raises(ValueError, match="control.downlink.integral_zero_hz = 5.0: expected below"):
        validate(bad)
    bad = dataclasses.replace(cfg, plant=dataclasses.replace(cfg.plant, fsm_px_per_rad=(1.0, 2.0, 2.0, 4.0)))
    with pytest.raises(ValueError, match="invertible"):
        validate(bad)


def test_from_dict_roundtrip_and_unknown_keys():
    cfg = config_from_dict({"uplink": {"crossover_hz": 2.5}, "commander": {"uplink_target_px": [30, 50]}})
    assert cfg.uplink.crossover_hz == 2.5
    assert cfg.commander.uplink_target_px == (30.0, 50.0)
    assert cfg.downlink == ControlConfig().downlink
    with pytest.raises(ValueError, match=r"control.uplink.crosover_hz: unknown key"):
        config_from_dict({"uplink": {"crosover_hz": 2.5}})
    with pytest.raises(ValueError, match=r"scenario.control.spiral = 3: expected a table"):
        config_from_dict({"spiral": 3}, prefix="scenario.control")
    with pytest.raises(ValueError, match=r"control.spiral.speed_px_per_s = 'fast'"):
        config_from_dict({"spiral": {"speed_px_per_s": "fast"}})


def test_schema_builds_the_same_config():
    """``pysim.schema.build(ControlConfig, table, "control")`` is the machinery: it builds what
    ``config_from_dict`` builds, and every key has a unit and a meaning."""
    table = {"uplink": {"crossover_hz": 2.5}, "commander": {"uplink_target_px": [30, 50]}}
    assert schema.build(ControlConfig, table, "control") == config_from_dict(table)
    rows = list(schema.describe(ControlConfig, "control."))
    keys = [r[0] for r in rows]
    assert "control.uplink.crossover_hz" in keys and "control.commander.loss_timeout_s" in keys
    n_fields = sum(len(dataclasses.fields(getattr(ControlConfig(), f.name)))
                   for f in dataclasses.fields(ControlConfig))
    assert len(rows) == n_fields
    assert all(r[1] and r[4] for r in rows)


def test_processing_config_is_a_schema_table():
    """[processing] lives with the flight software that runs it; its keys check like every table's."""
    cfg = schema.build(ProcessingConfig, {"track_window": 2, "pfa": 1e-3}, "processing")
    assert cfg.track_window == 2 and cfg.pfa == 1e-3 and cfg.statistic == "square-law"
    with pytest.raises(ValueError, match=r"processing.track_window = 3: expected one of 2, 4"):
        schema.build(ProcessingConfig, {"track_window": 3}, "processing")


def test_docs_list_every_key():
    from pathlib import Path

    docs = Path(__file__).resolve().parents[2] / "docs" / "control.md"
    assert keys_markdown() in docs.read_text(), "docs/control.md: regenerate the key table (keys_markdown())"
