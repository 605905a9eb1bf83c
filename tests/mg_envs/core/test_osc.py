"""Operational-space control: the resolved velocities realise the twist, the posture term stays
in the null space, saturation keeps the direction, and closed loops in MuJoCo reach target
poses on the 7-DoF arm (SE(3)) and the planar arm (SE(2))."""

import numpy as np
import pinocchio as pin
import pytest
from support.arm_tasks import JointStateTask

from mg_envs.core import arm_scene
from mg_envs.core.osc import OperationalSpaceController, OSCGains, twist_towards
from mg_envs.robots import load_robot

IIWA_POSTURE = np.array([0.3, 0.6, -0.2, -1.2, 0.4, 0.8, 0.1])
PLANAR_POSTURE = np.array([0.4, -0.6, 0.8, -0.5, 0.3])


def random_configurations(robot, count, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.7 * robot.q_lower, 0.7 * robot.q_upper, (count, robot.nq))


@pytest.mark.parametrize(("robot_name", "task"), [("iiwa14", "se3"), ("iiwa14", "position"), ("planar5", "se2")])
def test_resolved_velocities_realise_the_twist_and_the_posture_term_does_not_disturb_it(robot_name, task):
    robot = load_robot(robot_name)
    plain = OperationalSpaceController(robot, task, gains=OSCGains(damping=1e-7, posture_gain=0.0))
    with_posture = OperationalSpaceController(robot, task, gains=OSCGains(damping=1e-7, posture_gain=0.1))
    rng = np.random.default_rng(1)
    tested = 0
    for q in random_configurations(robot, 60):
        jacobian = plain.jacobian(q)
        if np.linalg.svd(jacobian, compute_uv=False).min() < 0.05:
            continue  # near a singularity the resolved speeds saturate (tested below)
        tested += 1
        twist = 0.01 * rng.normal(size=len(plain.rows))
        np.testing.assert_allclose(jacobian @ plain.joint_velocity(q, twist), twist, atol=1e-9)
        moved = with_posture.joint_velocity(q, twist)
        np.testing.assert_allclose(jacobian @ moved, twist, atol=1e-9)
        if len(plain.rows) < robot.nv:  # a redundant arm: the posture term changes the joint motion
            assert np.linalg.norm(moved - plain.joint_velocity(q, twist)) > 1e-4
    assert tested >= 20


def test_the_planar_arm_moves_only_in_its_plane():
    robot = load_robot("planar5")
    osc = OperationalSpaceController(robot, "se2")
    q = PLANAR_POSTURE
    qdot = osc.joint_velocity(q, np.array([0.1, -0.05, 0.2]))
    full = robot.frame_jacobian(q) @ qdot  # (v; ω) in world axes
    np.testing.assert_allclose(full[[2, 3, 4]], 0.0, atol=1e-12)


def test_without_a_twist_the_arm_moves_towards_its_rest_posture_only_in_the_null_space():
    robot = load_robot("iiwa14")
    osc = OperationalSpaceController(robot, "se3", rest=np.zeros(7), gains=OSCGains(damping=1e-7))
    qdot = osc.joint_velocity(IIWA_POSTURE, np.zeros(6))
    assert qdot @ (np.zeros(7) - IIWA_POSTURE) > 0  # towards the rest posture
    np.testing.assert_allclose(osc.jacobian(IIWA_POSTURE) @ qdot, 0.0, atol=1e-9)  # the flange stays


def test_saturation_scales_the_whole_velocity_into_the_limits():
    robot = load_robot("iiwa14")
    osc = OperationalSpaceController(robot, "se3", gains=OSCGains(damping=1e-7, posture_gain=0.0))
    twist = np.array([3.0, -2.0, 1.0, 0.5, 0.0, 2.0])
    qdot = osc.joint_velocity(IIWA_POSTURE, twist)
    assert np.max(np.abs(qdot) / robot.velocity_limits) == pytest.approx(1.0)
    realised = osc.jacobian(IIWA_POSTURE) @ qdot
    np.testing.assert_allclose(realised / np.linalg.norm(realised), twist / np.linalg.norm(twist), atol=1e-9)


def test_bad_arguments_are_rejected():
    robot = load_robot("iiwa14")
    with pytest.raises(ValueError, match="task must be one of"):
        OperationalSpaceController(robot, "se4")
    with pytest.raises(ValueError, match="a se2 twist has 3 components"):
        OperationalSpaceController(robot, "se2").joint_velocity(IIWA_POSTURE, np.zeros(6))
    with pytest.raises(ValueError, match="tracking_gain > 0"):
        OSCGains(tracking_gain=0.0)


def drive_to(robot_name, start, target, task, control, seconds=3.0, gain=3.0):
    """The arm in MuJoCo (ArmEnv, computed torque) driven by the controller towards `target`."""
    robot = load_robot(robot_name)
    env = JointStateTask(robot, arm_scene(robot).compile(), start, control=control, control_dt=0.004)
    env.reset(seed=0)
    osc = OperationalSpaceController(robot, task, rest=start)
    for _ in range(int(seconds / env.control_dt)):
        twist = twist_towards(robot.fk(env.q), target, gain, task)
        if control == "velocity":
            action = osc.joint_velocity(env.q, twist) / robot.velocity_limits
        else:
            action = osc.joint_acceleration(env.q, env.qdot, twist) / env.max_joint_acceleration
        _, _, terminated, _, info = env.step(np.clip(action, -1.0, 1.0))
        assert not terminated, info
    return robot.fk(env.q)


@pytest.mark.parametrize("control", ["velocity", "acceleration"])
def test_the_7dof_arm_reaches_a_target_pose_in_mujoco(control):
    robot = load_robot("iiwa14")
    start = robot.fk(IIWA_POSTURE)
    target = start.copy()
    target[:3, 3] += [0.1, -0.15, 0.08]
    target[:3, :3] = pin.rpy.rpyToMatrix(0.3, -0.2, 0.4) @ start[:3, :3]
    reached = drive_to("iiwa14", IIWA_POSTURE, target, "se3", control)
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-3
    assert np.linalg.norm(pin.log3(target[:3, :3] @ reached[:3, :3].T)) < 1e-2


def test_the_planar_arm_reaches_an_se2_target_in_mujoco():
    robot = load_robot("planar5")
    start = robot.fk(PLANAR_POSTURE)
    target = start.copy()
    target[:2, 3] += [-0.15, 0.2]
    target[:3, :3] = pin.rpy.rpyToMatrix(0.0, 0.0, 0.5) @ start[:3, :3]
    reached = drive_to("planar5", PLANAR_POSTURE, target, "se2", "velocity")
    np.testing.assert_allclose(reached[:3, 3], target[:3, 3], atol=1e-3)
    assert abs(pin.log3(target[:3, :3] @ reached[:3, :3].T)[2]) < 1e-2


def test_a_frame_beyond_the_flange_moves_with_the_twist_asked_of_it():
    robot = load_robot("iiwa14")
    offset = np.eye(4)
    offset[:3, 3] = [0.05, -0.02, 0.11]  # e.g. the pouring task's cup
    osc = OperationalSpaceController(robot, "se3", tool_offset=offset, gains=OSCGains(damping=1e-7, posture_gain=0.0))
    twist = np.array([0.02, -0.01, 0.03, 0.1, -0.2, 0.05])
    qdot = osc.joint_velocity(IIWA_POSTURE, twist)
    dt = 1e-6
    before, after = robot.fk(IIWA_POSTURE) @ offset, robot.fk(IIWA_POSTURE + dt * qdot) @ offset
    np.testing.assert_allclose((after[:3, 3] - before[:3, 3]) / dt, twist[:3], atol=1e-5)
    np.testing.assert_allclose(pin.log3(after[:3, :3] @ before[:3, :3].T) / dt, twist[3:], atol=1e-5)
    flange = OperationalSpaceController(robot, "se3", gains=OSCGains(damping=1e-7, posture_gain=0.0))
    assert np.linalg.norm(flange.joint_velocity(IIWA_POSTURE, twist) - qdot) > 1e-3  # not the flange's motion


def test_the_7dof_arm_tracks_a_constant_twist_in_mujoco():
    """Open loop: a constant world twist, resolved at every 4 ms step, moves the flange by v·t
    and turns it by Exp(ω·t) in the simulation."""
    robot = load_robot("iiwa14")
    env = JointStateTask(robot, arm_scene(robot).compile(), IIWA_POSTURE, control="velocity", control_dt=0.004)
    env.reset(seed=0)
    osc = OperationalSpaceController(robot, "se3", rest=IIWA_POSTURE)
    twist = np.array([0.08, -0.05, 0.04, 0.0, 0.3, -0.2])
    start, seconds = robot.fk(env.q), 0.8
    for _ in range(int(round(seconds / env.control_dt))):
        _, _, terminated, _, info = env.step(osc.joint_velocity(env.q, twist) / robot.velocity_limits)
        assert not terminated, info
    moved = robot.fk(env.q)
    np.testing.assert_allclose(moved[:3, 3] - start[:3, 3], seconds * twist[:3], atol=2e-3)
    turned = pin.log3(moved[:3, :3] @ start[:3, :3].T)
    np.testing.assert_allclose(turned, seconds * twist[3:], atol=1e-2)
