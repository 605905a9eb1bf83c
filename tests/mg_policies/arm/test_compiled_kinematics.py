"""The compiled kinematics agree with pinocchio's (`Robot.kinematics`)."""

import numpy as np
import pytest

from mg_envs.robots import load_robot
from mg_policies.arm.compiled_kinematics import REVOLUTE_Y, REVOLUTE_Z, CompiledKinematics, chain_of


@pytest.fixture(scope="module")
def iiwa():
    return load_robot("iiwa14")


def test_the_chain_reads_each_joints_axis(iiwa):
    """pinocchio's joints: RZ RY RZ, a revolute joint about −y (its RevoluteUnaligned), RZ RY RZ."""
    chain = chain_of(iiwa)
    z, y = REVOLUTE_Z, REVOLUTE_Y
    np.testing.assert_array_equal(chain.kinds, [z, y, z, y, z, y, z])
    np.testing.assert_array_equal(chain.axes[3], [0.0, -1.0, 0.0])


def test_poses_and_jacobians_match_pinocchio_across_the_joint_range(iiwa):
    compiled = CompiledKinematics(iiwa)
    rng = np.random.default_rng(4)
    for _ in range(200):
        q = rng.uniform(iiwa.q_lower - 0.5, iiwa.q_upper + 0.5)  # beyond the limits too: no wrap-around
        reference, ours = iiwa.kinematics(q), compiled(q)
        np.testing.assert_allclose(ours.ee_pose, reference.ee_pose, atol=1e-12)
        np.testing.assert_allclose(ours.ee_jacobian, reference.ee_jacobian, atol=1e-12)
        np.testing.assert_allclose(ours.sphere_centers, reference.sphere_centers, atol=1e-12)
        np.testing.assert_allclose(ours.sphere_jacobians, reference.sphere_jacobians, atol=1e-12)


def test_a_jacobian_predicts_the_motion_of_the_end_effector(iiwa):
    """A check independent of pinocchio: J q̇ dt is the flange's displacement to first order."""
    compiled = CompiledKinematics(iiwa)
    q, qdot, dt = np.full(7, 0.3), np.linspace(-1, 1, 7), 1e-6
    position, jacobian = compiled(q).ee_pose[:3, 3].copy(), compiled.ee_jacobian.copy()
    moved = compiled(q + qdot * dt).ee_pose[:3, 3]
    np.testing.assert_allclose((moved - position) / dt, jacobian[:3] @ qdot, atol=1e-5)


def test_a_rotation_about_any_axis_is_pinocchios_exponential():
    import pinocchio as pin

    from mg_policies.arm.compiled_kinematics import PRISMATIC, REVOLUTE, _joint_motion

    rng, motion = np.random.default_rng(1), np.empty((4, 4))
    for _ in range(100):
        axis, angle = rng.normal(size=3), rng.uniform(-4, 4)
        axis /= np.linalg.norm(axis)
        _joint_motion(REVOLUTE, axis, angle, motion)
        np.testing.assert_allclose(motion[:3, :3], pin.exp3(axis * angle), atol=1e-14)
        _joint_motion(PRISMATIC, axis, angle, motion)
        np.testing.assert_allclose(motion[:3, 3], axis * angle, atol=1e-15)
