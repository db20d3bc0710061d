"""Local sensors and actuators: eqs. 1-3 (LVDTs), eq. 4 (K_pose), eq. 5 (K_vcf), the LVDT noise."""
from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="module")
def plant(core):
    p = core.transceiver.PlantParams()
    p.lvdt_noise_density = 0.0
    return core.transceiver.Plant(p)


def _free_state(plant, r, quat):
    m = plant.model()
    b = m.bodies()[m.body_index("platform")]
    q = m.neutral()
    q[b["q_index"]:b["q_index"] + 3] = r
    q[b["q_index"] + 3:b["q_index"] + 7] = quat
    return q, np.zeros(m.nv)


def test_eqs_1_3_match_the_tree_kinematics(core, plant):
    """s_k is the displacement, along u_k in OGF, of the platform point that sat on coil k in the reference
    configuration: computed here from the multibody tree's body positions, independently of eqs. 1-3."""
    mb = core.multibody
    m = plant.model()
    og, pf = m.body_index("outer_gimbal"), m.body_index("platform")
    coils = m.point_forces()
    rng = np.random.default_rng(7)
    for _ in range(10):
        r = 1e-3 * rng.standard_normal(3)
        quat = rng.standard_normal(4)
        quat[3] = abs(quat[3]) + 5.0  # rotations of ~0.4 rad: far from linear
        quat /= np.linalg.norm(quat)
        q, v = _free_state(plant, r, quat)
        R, x, _ = mb.kinematics(m, q, v)
        s_tree = []
        for c in coils:
            x_pb = x[pf] + R[pf] @ c["location_b"]
            x_pa = x[og] + R[og] @ c["location_a"]
            s_tree.append((R[og].T @ (x_pb - x_pa)) @ c["direction_a"])
        np.testing.assert_allclose(plant.lvdt_displacements(r, quat), s_tree, atol=1e-15)
        y = plant.outputs_of(q, v)
        np.testing.assert_allclose(y.lvdt_s, s_tree, atol=1e-15)


@pytest.mark.parametrize("scale", [1e-7, 1e-6])
def test_k_pose_recovers_a_small_pose(plant, scale):
    """K_pose s(pose) = pose to first order; eq. 2's rotation is nonlinear at second order, which for a
    lever of 0.15 m leaves |error| <= 0.15 |theta|^2 ~ 1e-13 m against s ~ 1e-7 m, so 1e-5 relative holds."""
    K = plant.K_pose()
    rng = np.random.default_rng(8)
    for _ in range(20):
        pose = scale * rng.standard_normal(6)
        s = plant.lvdt_displacements(pose[:3], plant.pose_quaternion(pose))
        np.testing.assert_allclose(K @ s, pose, rtol=0, atol=1e-5 * np.max(np.abs(pose)))


def test_collocation_makes_k_pose_the_transpose_of_k_vcf(plant):
    """Collocated sensors measure along the coils' lines of action, so ds/du = (K_vcf^-1)^T and
    K_pose = K_vcf^T: eq. 4 by central differences and eq. 5 by its formula agree (to the differencing error)."""
    np.testing.assert_allclose(plant.K_pose(), plant.K_vcf().T, rtol=0, atol=1e-8 * np.max(np.abs(plant.K_vcf())))


def test_k_vcf_is_the_inverse_of_eq5(plant):
    np.testing.assert_allclose(plant.K_vcf() @ plant.K_vcf_inverse(), np.eye(6), atol=1e-12)
    # eq. 5 columns: [u_k; (v_vc_pcm - v_body2joint) x u_k]
    g = plant.geometry()
    A = plant.K_vcf_inverse()
    for k in range(6):
        lever = np.asarray(g["v_vc_ogcm"][k]) - (np.asarray(g["v_inb2joint"]) - np.asarray(g["v_body2joint"])) \
            - np.asarray(g["v_body2joint"])
        np.testing.assert_allclose(A[:, k], np.r_[g["u_vc"][k], np.cross(lever, g["u_vc"][k])], atol=1e-15)


@pytest.mark.parametrize("wrench", [[0, 0, 0, 1e-3, 0, 0], [0, 0, 0, 0, -2e-3, 0], [0, 0, 0, 3e-4, 1e-4, -5e-4],
                                    [1e-2, -2e-2, 5e-3, 0, 0, 0]])
def test_k_vcf_forces_produce_the_wrench(core, plant, wrench):
    """The multibody force elements, fed the coil forces K_vcf [f; tau], put exactly [f; tau] on the platform
    (about its free-joint point, here its mass centre) and the reaction on the outer gimbal."""
    mb = core.multibody
    m = plant.model()
    wrench = np.asarray(wrench, float)
    forces = plant.K_vcf() @ wrench
    q, v = m.neutral(), np.zeros(m.nv)
    f_ext, _tau, _V = mb.external_forces(m, q, v, forces)
    pf = m.bodies()[m.body_index("platform")]
    og = m.body_index("outer_gimbal")
    n_cm, f = f_ext[m.body_index("platform")][:3], f_ext[m.body_index("platform")][3:]
    n_joint = n_cm - np.cross(np.asarray(pf["bodytojoint"]), f)  # moment about the joint point
    scale = np.max(np.abs(wrench))
    np.testing.assert_allclose(f, wrench[:3], atol=1e-12 * scale)
    np.testing.assert_allclose(n_joint, wrench[3:], atol=1e-12 * scale)
    np.testing.assert_allclose(f_ext[og][3:], -wrench[:3], atol=1e-12 * scale)
    # The reaction's moment about the (shared) joint point cancels the platform's: angular momentum kept.
    og_b = m.bodies()[og]
    joint_from_og = np.asarray(pf["inbtojoint"])
    n_og_joint = f_ext[og][:3] - np.cross(joint_from_og, f_ext[og][3:])
    np.testing.assert_allclose(n_og_joint, -wrench[3:], atol=1e-12 * scale)
    assert og_b["name"] == "outer_gimbal"


def _noise_run(core, seed, n, h=1e-3, density=1e-9):
    tr = core.transceiver
    p = tr.PlantParams()
    p.seed = seed
    p.lvdt_noise_density = density
    plant = tr.Plant(p)
    u = tr.PlantInputs()
    plant.initialize(0.0, u)
    s = np.empty((n, 6))
    for k in range(n):
        s[k] = plant.step(k * h, h, u).lvdt_s
    return s


def test_lvdt_noise_psd_is_one_nm_per_root_hz(core):
    """Plant at rest: the LVDT outputs are the noise alone. Welch PSD (one-sided) is 1.0 nm/sqrt(Hz) within
    10 % per channel and white (flat to 10 % across the band). With 2^15 samples and 1024-sample Hann
    segments (63 averages), the relative standard error of a band mean over 256 bins is below 1 %."""
    from scipy import signal

    h = 1e-3
    s = _noise_run(core, seed=42, n=2**15, h=h)
    f, P = signal.welch(s, fs=1 / h, nperseg=1024, axis=0)
    band = (f > 0) & (f < 0.5 / h)
    level = np.sqrt(np.mean(P[band], axis=0))
    np.testing.assert_allclose(level, 1e-9, rtol=0.10)
    low = np.mean(P[band & (f < 125)], axis=0)
    high = np.mean(P[band & (f > 375)], axis=0)
    np.testing.assert_allclose(low / high, 1.0, rtol=0.10)
    # independent channels
    corr = np.corrcoef(s.T)
    assert np.max(np.abs(corr - np.eye(6))) < 5 / np.sqrt(len(s))


def test_lvdt_noise_scales_with_the_step(core):
    """sigma = density / sqrt(2 h): the PSD stays 1 nm/sqrt(Hz) at h = 5 ms."""
    h = 5e-3
    s = _noise_run(core, seed=3, n=8192, h=h)
    assert np.std(s) == pytest.approx(1e-9 / np.sqrt(2 * h), rel=0.03)  # 49152 samples: 0.3 % standard error


def test_noise_is_seeded(core):
    a = _noise_run(core, seed=11, n=50)
    b = _noise_run(core, seed=11, n=50)
    c = _noise_run(core, seed=12, n=50)
    np.testing.assert_array_equal(a, b)  # bit for bit
    assert np.all(a != c)
