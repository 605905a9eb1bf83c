"""The pouring scene's physics: the cup keeps its balls upright, empties when tilted, and the
pot keeps the balls that fall into it."""

import mujoco
import numpy as np
import pytest
from support.arm_tasks import JointStateTask

from mg_envs.robots import load_robot
from mg_envs.se3_pour import poses, scene

UPRIGHT = poses.pour_configurations()[0]  # the pre-pour configuration: the cup upright over the pot


@pytest.fixture
def task():
    robot = load_robot("iiwa14")
    env = JointStateTask(robot, scene.pour_scene(robot).compile(), UPRIGHT, control="velocity", control_dt=0.004)
    env.reset(seed=0)
    scene.place_balls_in_cup(env.model, env.data)
    return env


def hold(task, seconds: float, joint_velocity=None) -> None:
    action = np.zeros(7) if joint_velocity is None else joint_velocity / task.robot.velocity_limits
    for _ in range(int(round(seconds / task.control_dt))):
        _, _, terminated, _, _ = task.step(action)
        assert not terminated


def test_the_cup_stands_upright_beside_the_flange_with_its_balls_on_its_base(task):
    pose = scene.cup_pose(task.model, task.data)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, 1], atol=1e-6)
    flange = task.robot.fk(UPRIGHT)
    np.testing.assert_allclose(pose, flange @ scene.cup_offset_from_flange(), atol=1e-12)  # pinocchio = MuJoCo
    axis_point = flange[:3, 3] + scene.CUP_OFFSET * flange[:3, 2]  # the cup's axis passes here, mid-height
    middle = pose[:3, 3] + 0.5 * (scene.WALL + scene.CUP_HEIGHT) * pose[:3, 2]
    np.testing.assert_allclose(middle, axis_point, atol=1e-12)
    assert scene.balls_in_cup(task.model, task.data) == 4 and scene.balls_in_pot(task.model, task.data) == 0


def test_an_upright_cup_keeps_its_four_balls_for_two_seconds(task):
    hold(task, 2.0)
    assert scene.balls_in_cup(task.model, task.data) == 4


def test_turning_the_last_joint_pours_the_cup_into_the_pot(task):
    hold(task, 0.5)
    turn = np.zeros(7)
    turn[6] = 1.0  # joint 7 at 1 rad/s for 2.44 s: the cup turned by the pouring tilt about the flange's axis
    hold(task, poses.POUR_TILT, turn)
    hold(task, 1.0)
    assert np.degrees(np.arccos(scene.cup_pose(task.model, task.data)[2, 2])) == pytest.approx(140, abs=2)
    assert scene.balls_in_cup(task.model, task.data) == 0
    assert scene.balls_in_pot(task.model, task.data) == 4


def test_balls_dropped_over_the_pot_stay_in_it(task):
    for i, (dx, dy) in enumerate(scene.BALL_OFFSETS):
        joint = task.model.joint(f"ball_{i}")
        address = joint.qposadr[0]
        task.data.qpos[address : address + 3] = [scene.POT_CENTER[0] + 2 * dx, scene.POT_CENTER[1] + 2 * dy, 0.9]
    mujoco.mj_forward(task.model, task.data)
    hold(task, 1.5)
    assert scene.balls_in_pot(task.model, task.data) == 4
    heights = [task.data.xpos[task.model.body(f"ball_{i}").id][2] for i in range(4)]
    np.testing.assert_allclose(
        heights, scene.TABLE_TOP + scene.WALL + scene.BALL_RADIUS, atol=2e-3
    )  # at rest on its base


def test_every_balls_centre_of_mass_is_its_spheres_centre(task):
    for i in range(scene.BALLS):
        body = task.model.body(f"ball_{i}")
        np.testing.assert_array_equal(task.model.body_ipos[body.id], 0.0)
        np.testing.assert_allclose(task.data.xipos[body.id], task.data.geom_xpos[task.model.geom(f"ball_{i}").id])
