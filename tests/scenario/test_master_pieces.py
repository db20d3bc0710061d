"""Pieces of the master checked against the plant library (pysim._core.transceiver)."""
from __future__ import annotations

import numpy as np
import pytest

from pysim import _core as core, cosim


def test_initial_error_direction_lands_the_spot_where_asked():
    # eqs. 6-10 as the plant library implements them, with every attitude at identity
    plant = core.transceiver.Plant(core.transceiver.PlantParams())
    for err in ([0.0, 0.0], [75.0, -40.0], [-150.0, 120.0], [3.3, -0.7], [400.0, 250.0]):
        d = cosim.uplink_direction_for_error(err)
        assert np.linalg.norm(d) == pytest.approx(1.0, abs=1e-15)
        pos = np.asarray(plant.uplink_position([0.0, 0.0, 0.0, 1.0], d))
        np.testing.assert_allclose(pos - 64.0, err, rtol=0, atol=1e-9)


def test_plant_matrices_are_the_plant_librarys():
    K_pose, K_vcf = cosim.plant_matrices()
    assert K_pose.shape == K_vcf.shape == (6, 6)
    # K_pose inverts the sensor geometry: a small pose read through the LVDTs comes back
    plant = core.transceiver.Plant(core.transceiver.PlantParams())
    pose = np.array([1e-5, -2e-5, 3e-5, 2e-5, -1e-5, 4e-5])
    s = np.asarray(plant.lvdt_displacements(pose[:3], plant.pose_quaternion(pose)))
    np.testing.assert_allclose(K_pose @ s, pose, rtol=1e-3, atol=1e-12)
