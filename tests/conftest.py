"""Fixtures shared by the test folders: FMU drivers (see tests/support/fmu_support.py)."""
from __future__ import annotations

import shutil
from pathlib import Path

import fmpy
import pytest
from fmu_support import Driver, glue_test_fmu


@pytest.fixture
def glue_fmu():
    """The glue test model's path by FMI version."""
    return glue_test_fmu


@pytest.fixture
def make_driver(unzip):
    """Instantiates an FMU (extracted into a temporary folder) behind a Driver."""
    drivers = []

    def _make(path, instance_name: str = "inst", logging_on: bool = False) -> Driver:
        d = Driver(path, unzip(path), instance_name, logging_on)
        drivers.append(d)
        return d

    return _make


@pytest.fixture
def unzip(tmp_path_factory):
    """Extracts an FMU once per test into a temporary folder."""
    made = []

    def _unzip(path: Path) -> Path:
        d = Path(fmpy.extract(str(path), unzipdir=str(tmp_path_factory.mktemp("fmu"))))
        made.append(d)
        return d

    yield _unzip
    for d in made:
        shutil.rmtree(d, ignore_errors=True)
