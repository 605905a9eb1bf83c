"""The parallel-jaw gripper on the 7-DoF arm grasps: in MuJoCo it picks a 4 cm, 0.1 kg cube off a
table, lifts it 10 cm, swings it round the base and holds it, the cube hanging from the pads;
and ArmEnv's joint groups (arm by computed torque, gripper by its servo) close on it and lift it."""

import mujoco
import numpy as np
import pytest
from support.arm_tasks import JointStateTask

from mg_envs.core import ArmEnv
from mg_envs.robots import load_robot

TIMESTEP = 0.002
BOX_HALF, BOX_MASS = 0.02, 0.1
# the gripper points straight down above the table: q2 - q4 + q6 = pi
Q_GRASP = np.array([0.0, 0.6, 0.0, -1.4, 0.0, np.pi - 2.0, 0.0])
LIFT, SWING = 0.10, 0.8  # m up, then rad about the base (j1)
CLOSE_S, LIFT_S, SWING_S, HOLD_S = 0.5, 0.5, 0.5, 1.0


def lifted_configuration(robot, q, height, iterations=20):
    """Arm configuration with the tcp `height` higher, same orientation (Gauss-Newton IK)."""
    arm = len(robot.arm_joint_names)
    target = robot.fk(q)
    target[2, 3] += height
    q = q.copy()
    for _ in range(iterations):
        pose = robot.fk(q)
        rotation_error = 0.5 * sum(np.cross(pose[:3, i], target[:3, i]) for i in range(3))
        error = np.concatenate([target[:3, 3] - pose[:3, 3], rotation_error])
        q[:arm] += np.linalg.lstsq(robot.frame_jacobian(q)[:, :arm], error, rcond=None)[0]
    np.testing.assert_allclose(robot.fk(q), target, atol=1e-9)
    return q


def smooth(t, start, duration):
    """Cosine ramp 0 -> 1 over [start, start + duration], and its time derivative."""
    s = np.clip((t - start) / duration, 0.0, 1.0)
    moving = 0.0 < s < 1.0
    return 0.5 - 0.5 * np.cos(np.pi * s), moving * 0.5 * np.pi * np.sin(np.pi * s) / duration


def grasp_scene(robot, q):
    """The robot, a table under the tcp, and a free cube on it between the open fingers,
    its centre 5 mm below the tcp so that the fingertips clear the table."""
    spec = robot.mj_spec.copy()
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    tcp = robot.fk(q)[:3, 3]
    center = tcp - [0.0, 0.0, 0.005]
    table_top = center[2] - BOX_HALF
    spec.worldbody.add_geom(
        name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.1, 0.1, 0.01], pos=[tcp[0], tcp[1], table_top - 0.01]
    )
    # explicit inertia (the robot's compiler has inertiafromgeom="false"), centred: a body added
    # to a spec with a mass but no ipos gets its centre of mass at the body's own position
    box = spec.worldbody.add_body(
        name="box", pos=center.tolist(), mass=BOX_MASS, ipos=[0, 0, 0], inertia=[BOX_MASS * (2 * BOX_HALF) ** 2 / 6] * 3
    )
    box.add_freejoint(name="box_free")
    box.add_geom(name="box_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[BOX_HALF] * 3)
    return spec.compile(), table_top


def pick_and_hold(close):
    """Close (or not) on the cube, lift, swing and hold; the arm tracks its joint trajectory with
    computed torques (a stiff, critically damped joint servo), so contacts act on a dynamic arm.
    Returns per-step times, cube centres in the tcp frame, cube heights above the table, finger
    positions and finger speeds."""
    robot = load_robot("iiwa14_gripper")
    q_grasp = np.concatenate([Q_GRASP, [0.04, 0.04]])
    q_lift = lifted_configuration(robot, q_grasp, LIFT)[:7]
    model, table_top = grasp_scene(robot, q_grasp)
    data = mujoco.MjData(model)
    arm_q = [model.jnt_qposadr[model.joint(n).id] for n in robot.arm_joint_names]
    arm_v = [model.jnt_dofadr[model.joint(n).id] for n in robot.arm_joint_names]
    finger_q = [model.jnt_qposadr[model.joint(n).id] for n in robot.tool_joint_names]
    finger_v = [model.jnt_dofadr[model.joint(n).id] for n in robot.tool_joint_names]
    tcp, box = model.site(robot.ee_frame).id, model.body("box").id
    data.qpos[arm_q], data.qpos[finger_q] = Q_GRASP, 0.04
    data.ctrl[model.actuator("gripper_fingers").id] = -0.01 if close else 0.04
    omega = 30.0
    log = []
    for step in range(int((CLOSE_S + LIFT_S + SWING_S + HOLD_S) / TIMESTEP)):
        t = step * TIMESTEP
        lift, lift_rate = smooth(t, CLOSE_S, LIFT_S)
        swing, swing_rate = smooth(t, CLOSE_S + LIFT_S, SWING_S)
        q_ref = Q_GRASP + lift * (q_lift - Q_GRASP)
        qd_ref = lift_rate * (q_lift - Q_GRASP)
        q_ref[0] += SWING * swing
        qd_ref[0] += SWING * swing_rate
        mujoco.mj_step1(model, data)
        acceleration = np.zeros(model.nv)
        acceleration[arm_v] = omega**2 * (q_ref - data.qpos[arm_q]) + 2 * omega * (qd_ref - data.qvel[arm_v])
        torque = np.zeros(model.nv)
        mujoco.mj_mulM(model, data, torque, acceleration)
        data.qfrc_applied[arm_v] = torque[arm_v] + data.qfrc_bias[arm_v]
        mujoco.mj_step2(model, data)
        in_tcp = data.site_xmat[tcp].reshape(3, 3).T @ (data.xpos[box] - data.site_xpos[tcp])
        log.append((data.time, *in_tcp, data.xpos[box][2] - table_top, *data.qpos[finger_q], *data.qvel[finger_v]))
    log = np.asarray(log)
    return log[:, 0], log[:, 1:4], log[:, 4], log[:, 5:7], log[:, 7:9]


@pytest.fixture(scope="module")
def closed():
    return pick_and_hold(close=True)


def test_the_closed_gripper_lifts_swings_and_holds_the_cube(closed):
    time, in_tcp, height, _, _ = closed
    grasped = in_tcp[np.searchsorted(time, CLOSE_S)]
    np.testing.assert_allclose(grasped, [0, 0, 0.005], atol=1e-3)  # centred between the pads
    after = time >= CLOSE_S
    slip = np.linalg.norm(in_tcp[after] - grasped, axis=1)
    assert slip.max() < 0.01, f"the cube slipped {slip.max() * 1000:.1f} mm in the grasp"
    hold = time >= CLOSE_S + LIFT_S + SWING_S
    assert height[hold].min() > BOX_HALF + LIFT - 0.01  # lifted with the tcp, off the table
    # held still for the last second: the cube does not creep out of the pads
    assert np.ptp(in_tcp[hold], axis=0).max() < 1e-3


def test_the_closed_gripper_squeezes_the_cube_symmetrically_without_jitter(closed):
    time, _, _, fingers, finger_speeds = closed
    squeezing = time >= 0.2  # closed within 0.2 s
    np.testing.assert_allclose(fingers[squeezing], BOX_HALF, atol=1e-3)  # each pad on a cube face
    assert np.abs(fingers[squeezing, 0] - fingers[squeezing, 1]).max() < 1e-4  # the equality holds
    still = (time >= 0.2) & (time < CLOSE_S) | (time >= CLOSE_S + LIFT_S + SWING_S + 0.1)
    assert np.abs(finger_speeds[still]).max() < 1e-3


def test_the_open_gripper_leaves_the_cube_on_the_table():
    """Without closing, the same motion leaves the cube behind: the test above can fail."""
    _, in_tcp, height, fingers, _ = pick_and_hold(close=False)
    np.testing.assert_allclose(height[-1], BOX_HALF, atol=2e-3)
    assert np.linalg.norm(in_tcp[-1]) > 0.1
    np.testing.assert_allclose(fingers[-1], 0.04, atol=1e-4)


class GraspEnv(JointStateTask):
    """The arm with the gripper over the cube of `grasp_scene`, through ArmEnv's joint groups:
    arm joint velocities by computed torque, the gripper by its position servo."""

    def __init__(self):
        robot = load_robot("iiwa14_gripper")
        start = np.concatenate([Q_GRASP, [0.04, 0.04]])
        model, self.table_top = grasp_scene(robot, start)
        super().__init__(robot, model, start, control="velocity", control_dt=0.004, tool_control="position")

    def reset_model(self):
        super().reset_model()
        self.data.ctrl[self._tool_servo] = 0.04  # open

    def cube_height(self) -> float:
        return float(self.data.body("box").xpos[2] - self.table_top)


def grasp_and_lift(gripper_action: float):
    """Close (-1) or open (+1) the gripper for 0.5 s, then drive the arm to the lifted
    configuration by joint-velocity actions for 1.5 s; returns the env and the cube's heights."""
    env = GraspEnv()
    env.reset(seed=0)
    q_lift = lifted_configuration(env.robot, env.start, LIFT)[:7]
    heights = []
    for step in range(int(2.0 / env.control_dt)):
        arm = np.zeros(7)
        if step * env.control_dt >= CLOSE_S:
            arm = np.clip(2.0 * (q_lift - env.q[:7]) / env.robot.velocity_limits[:7], -0.2, 0.2)
        _, _, terminated, _, info = env.step(np.r_[arm, gripper_action].astype(np.float32))
        assert not terminated and not info["diverged"]
        heights.append(env.cube_height())
    return env, np.asarray(heights)


def test_arm_env_joint_groups_close_the_gripper_on_the_cube_and_lift_it():
    env, heights = grasp_and_lift(gripper_action=-1.0)
    assert env.action_space.shape == (8,) and env.action_slices == {"arm": slice(0, 7), "gripper": slice(7, 8)}
    np.testing.assert_allclose(env.q[7:], BOX_HALF, atol=1e-3)  # the pads on the cube's faces
    assert heights[-1] > BOX_HALF + LIFT - 0.01  # lifted with the tcp
    in_tcp = env.data.site(env.robot.ee_frame).xmat.reshape(3, 3).T @ (
        env.data.body("box").xpos - env.data.site(env.robot.ee_frame).xpos
    )
    np.testing.assert_allclose(in_tcp, [0, 0, 0.005], atol=3e-3)  # still centred between the pads


def test_arm_env_with_an_open_gripper_leaves_the_cube_on_the_table():
    env, heights = grasp_and_lift(gripper_action=1.0)
    np.testing.assert_allclose(heights[-1], BOX_HALF, atol=2e-3)
    np.testing.assert_allclose(env.q[7:], 0.04, atol=1e-3)


def test_tool_control_needs_a_tool_and_the_arm_needs_motors():
    robot = load_robot("iiwa14")
    with pytest.raises(ValueError, match="has no tool"):
        ArmEnv(robot, robot.mj_spec.compile(), "velocity", 0.002, tool_control="position")
    with pytest.raises(ValueError, match="tool_control must be one of"):
        ArmEnv(load_robot("iiwa14_gripper"), robot.mj_spec.compile(), "velocity", 0.002, tool_control="torque")
