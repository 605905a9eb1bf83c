import numpy as np
import pytest
import torch

from mg_envs.robots import load_robot
from mg_policies.arm.batched_kinematics import BatchedKinematics


def random_configurations(robot, count, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.q_lower, robot.q_upper, size=(count, robot.nq))


@pytest.mark.parametrize("name,frames", [("iiwa14", ("flange",)), ("iiwa14_gripper", ("flange", "gripper_tcp"))])
def test_frames_and_spheres_equal_pinocchio(name, frames):
    robot = load_robot(name)
    kinematics = BatchedKinematics(robot, frames)
    q = random_configurations(robot, 20)
    joint_poses = kinematics.joint_poses(torch.as_tensor(q))
    for frame in frames:
        poses = kinematics.frame_pose(torch.as_tensor(q), frame, joint_poses).numpy()
        expected = np.array([robot.fk(config, frame) for config in q])
        np.testing.assert_allclose(poses, expected, atol=1e-12)
    centers = kinematics.sphere_centers(torch.as_tensor(q), joint_poses).numpy()
    np.testing.assert_allclose(centers, np.array([robot.sphere_centers(config) for config in q]), atol=1e-12)


def test_planar_arm_and_batch_shapes():
    robot = load_robot("planar5")
    kinematics = BatchedKinematics(robot, (robot.ee_frame,))
    q = torch.as_tensor(random_configurations(robot, 6).reshape(2, 3, robot.nq))
    poses = kinematics.frame_pose(q, robot.ee_frame)
    assert poses.shape == (2, 3, 4, 4)
    np.testing.assert_allclose(poses[1, 2].numpy(), robot.fk(q[1, 2].numpy()), atol=1e-12)
    with pytest.raises(ValueError, match="no collision spheres"):
        kinematics.sphere_centers(q)


def test_gradient_equals_the_frame_jacobian():
    """d(position)/dq by autograd equals pinocchio's linear Jacobian rows."""
    robot = load_robot("iiwa14_gripper")
    kinematics = BatchedKinematics(robot, ("gripper_tcp",))
    q0 = random_configurations(robot, 1, seed=3)[0]
    q = torch.as_tensor(q0).requires_grad_(True)
    jacobian = torch.autograd.functional.jacobian(lambda x: kinematics.frame_pose(x, "gripper_tcp")[:3, 3], q)
    np.testing.assert_allclose(jacobian.numpy(), robot.frame_jacobian(q0, "gripper_tcp")[:3], atol=1e-10)
