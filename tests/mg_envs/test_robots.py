"""MuJoCo and pinocchio read the same MJCF: their kinematics must agree, and the collision
spheres must contain the collision geoms."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from mg_envs.robots import ROBOTS, _inline_frames, _pinocchio_model_from_text, load_robot

ROBOT_NAMES = sorted(ROBOTS)


def random_configurations(robot, count, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.q_lower, robot.q_upper, size=(count, robot.nq))


def mujoco_frame(robot, name):
    """(object type, id) of the MuJoCo site or body called `name`."""
    for obj in (mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_BODY):
        obj_id = mujoco.mj_name2id(robot.mj_model, obj, name)
        if obj_id >= 0:
            return obj, obj_id
    raise KeyError(name)


def mujoco_pose_and_jacobian(robot, data, name):
    obj, obj_id = mujoco_frame(robot, name)
    jac_p, jac_r = np.zeros((3, robot.mj_model.nv)), np.zeros((3, robot.mj_model.nv))
    pose = np.eye(4)
    if obj == mujoco.mjtObj.mjOBJ_SITE:
        pose[:3, :3], pose[:3, 3] = data.site_xmat[obj_id].reshape(3, 3), data.site_xpos[obj_id]
        mujoco.mj_jacSite(robot.mj_model, data, jac_p, jac_r, obj_id)
    else:
        pose[:3, :3], pose[:3, 3] = data.xmat[obj_id].reshape(3, 3), data.xpos[obj_id]
        mujoco.mj_jacBody(robot.mj_model, data, jac_p, jac_r, obj_id)
    return pose, np.vstack([jac_p, jac_r])


def arm_dofs(robot):
    """MuJoCo dof indices of the joints pinocchio models, in pinocchio's order."""
    model = robot.mj_model
    return [model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in robot.joint_names]


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_pinocchio_and_mujoco_agree_on_fk_and_jacobians(name):
    robot = load_robot(name)
    data = mujoco.MjData(robot.mj_model)
    dofs = arm_dofs(robot)
    # every body and site: the arm's links, the tool's palm and fingers, the flange, the tcp
    frames = [f.name for f in robot.pin_model.frames if f.type in (pin.BODY, pin.OP_FRAME)]
    assert robot.ee_frame in frames
    for q in random_configurations(robot, 100):
        data.qpos[dofs] = q
        mujoco.mj_kinematics(robot.mj_model, data)
        mujoco.mj_comPos(robot.mj_model, data)
        for frame in frames:
            pose, jacobian = mujoco_pose_and_jacobian(robot, data, frame)
            np.testing.assert_allclose(robot.fk(q, frame), pose, atol=1e-9, err_msg=frame)
            np.testing.assert_allclose(robot.frame_jacobian(q, frame), jacobian[:, dofs], atol=1e-9, err_msg=frame)


@pytest.mark.parametrize("name", [n for n in ROBOT_NAMES if ROBOTS[n].spheres])
def test_sphere_jacobians_match_finite_differences(name):
    robot = load_robot(name)
    q = random_configurations(robot, 1, seed=1)[0]
    centers, jacobians = robot.sphere_jacobians(q)
    eps = 1e-6
    numeric = np.stack(
        [(robot.sphere_centers(q + eps * e) - robot.sphere_centers(q - eps * e)) / (2 * eps) for e in np.eye(robot.nv)],
        axis=-1,
    )
    np.testing.assert_allclose(centers, robot.sphere_centers(q))
    np.testing.assert_allclose(jacobians, numeric, atol=1e-8)


def unit_vectors(rng, count):
    v = rng.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def geom_surface_points(model, data, geom_id, rng, count=400):
    """Points sampled on the surface of a capsule, cylinder, sphere or box geom, in world."""
    kind, size = mujoco.mjtGeom(model.geom_type[geom_id]), model.geom_size[geom_id]
    if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
        radius, half = size[0], size[1]
        angle = rng.uniform(0, 2 * np.pi, count)
        side = np.stack([radius * np.cos(angle), radius * np.sin(angle), rng.uniform(-half, half, count)], axis=1)
        end = rng.choice([-half, half], count)
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            caps = radius * unit_vectors(rng, count)
            caps[:, 2] = np.abs(caps[:, 2]) * np.sign(end) + end
        else:
            disc = radius * np.sqrt(rng.uniform(size=count))
            caps = np.stack([disc * np.cos(angle), disc * np.sin(angle), end], axis=1)
        local = np.vstack([side, caps])
    elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        local = size[0] * unit_vectors(rng, count)
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        local = rng.uniform(-1, 1, size=(count, 3))
        face = rng.integers(0, 3, count)
        local[np.arange(count), face] = np.sign(local[np.arange(count), face])
        local = local * size[:3]
    else:
        raise NotImplementedError(f"geom type {kind}")
    return local @ data.geom_xmat[geom_id].reshape(3, 3).T + data.geom_xpos[geom_id]


@pytest.mark.parametrize("name", [n for n in ROBOT_NAMES if ROBOTS[n].spheres])
def test_spheres_cover_every_collision_geom(name):
    robot = load_robot(name)
    model = robot.mj_model
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    robot_geoms = [g for g in range(model.ngeom) if model.geom_contype[g] or model.geom_conaffinity[g]]
    for q in random_configurations(robot, 5, seed=3):
        data.qpos[arm_dofs(robot)] = q
        mujoco.mj_kinematics(model, data)
        centers = robot.sphere_centers(q)
        for geom in robot_geoms:
            points = geom_surface_points(model, data, geom, rng)
            gap = np.linalg.norm(points[:, None] - centers[None], axis=2) - robot.spheres.radii[None]
            outside = gap.min(axis=1)
            assert outside.max() <= 0.01, (
                f"{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom)}: a surface point lies "
                f"{outside.max():.3f} m outside the spheres"
            )


def test_sphere_count_of_the_7dof_arm_matches_the_thesis():
    assert len(load_robot("iiwa14").spheres) == 35


def test_kinematics_follow_the_published_iiwa14_link_lengths():
    robot = load_robot("iiwa14")
    q = np.zeros(robot.nq)
    joint_heights = [robot.fk(q, f"link{i}")[2, 3] for i in (2, 4, 6)]
    np.testing.assert_allclose(np.diff([0.0, *joint_heights]), [0.360, 0.420, 0.400], atol=1e-12)
    np.testing.assert_allclose(robot.fk(q)[2, 3] - joint_heights[-1], 0.126, atol=1e-12)
    np.testing.assert_allclose(np.degrees(robot.q_upper), [170, 120, 170, 120, 170, 120, 175], atol=1e-3)
    np.testing.assert_allclose(np.degrees(robot.velocity_limits), [85, 85, 100, 75, 130, 135, 135], atol=1e-3)
    np.testing.assert_allclose(robot.torque_limits, [320, 320, 176, 176, 110, 40, 40])


def test_unknown_robot_and_frame_are_rejected():
    with pytest.raises(ValueError, match="unknown robot"):
        load_robot("ur5")
    with pytest.raises(ValueError, match="no frame"):
        load_robot("iiwa14").fk(np.zeros(7), "gripper_tip")


@pytest.mark.parametrize("name", ROBOT_NAMES)
def test_pinocchio_and_mujoco_agree_on_the_mass_matrix(name):
    robot = load_robot(name)
    data = mujoco.MjData(robot.mj_model)
    dofs = arm_dofs(robot)
    for q in random_configurations(robot, 10, seed=4):
        data.qpos[dofs] = q
        mujoco.mj_forward(robot.mj_model, data)
        mass = np.zeros((robot.mj_model.nv, robot.mj_model.nv))
        mujoco.mj_fullM(robot.mj_model, data, mass)
        pin_mass = np.triu(pin.crba(robot.pin_model, robot.pin_data, q))  # armature included
        np.testing.assert_allclose(pin_mass + np.triu(pin_mass, 1).T, mass[np.ix_(dofs, dofs)], atol=1e-9)


def test_planar5_moves_in_the_horizontal_plane_with_0_25_m_links():
    robot = load_robot("planar5")
    assert robot.joint_names == ("j1", "j2", "j3", "j4", "j5") and robot.ee_frame == "tip"
    q = np.zeros(robot.nq)
    h = 0.1  # the plane of the arm
    np.testing.assert_allclose(robot.fk(q), [[1, 0, 0, 1.25], [0, 1, 0, 0], [0, 0, 1, h], [0, 0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose([robot.fk(q, f"link{i}")[0, 3] for i in range(1, 6)], [0, 0.25, 0.5, 0.75, 1.0])
    for q in random_configurations(robot, 50, seed=5):
        tip, link5 = robot.fk(q), robot.fk(q, "link5")
        np.testing.assert_allclose(tip[:3, 2], [0, 0, 1], atol=1e-12)  # every joint turns about +z
        np.testing.assert_allclose(tip[2, 3], h, atol=1e-12)
        np.testing.assert_allclose(tip[:3, 3] - link5[:3, 3], 0.25 * tip[:3, 0], atol=1e-12)  # x along link 5
        jacobian = robot.frame_jacobian(q)
        np.testing.assert_allclose(jacobian[[2, 3, 4]], 0.0, atol=1e-12)  # no z, roll or pitch motion
        np.testing.assert_allclose(jacobian[5], 1.0, atol=1e-12)
    np.testing.assert_allclose(np.degrees(robot.q_upper), [150] * 5, atol=1e-3)
    np.testing.assert_allclose(robot.q_lower, -robot.q_upper)
    np.testing.assert_allclose(robot.velocity_limits, [2.0] * 5)
    np.testing.assert_allclose(robot.torque_limits, [40, 30, 20, 10, 5])


def test_iiwa14_gripper_is_the_arm_with_the_gripper_at_its_flange():
    arm, robot = load_robot("iiwa14"), load_robot("iiwa14_gripper")
    fingers = ("gripper_finger_left_slide", "gripper_finger_right_slide")
    assert robot.arm_joint_names == arm.joint_names and robot.tool_joint_names == fingers
    assert robot.joint_names == arm.joint_names + fingers and robot.ee_frame == "gripper_tcp"
    assert arm.tool_joint_names == ()
    np.testing.assert_allclose(robot.q_lower[7:], 0.0)
    np.testing.assert_allclose(robot.q_upper[7:], 0.04)
    np.testing.assert_allclose(robot.velocity_limits, [*arm.velocity_limits, 0.1, 0.1])
    # the servo's forcerange on the driven finger; the coupled finger has no actuator of its own
    np.testing.assert_allclose(robot.torque_limits, [*arm.torque_limits, 40, np.inf])
    assert len(robot.spheres) == len(arm.spheres) + 7
    palm = robot.mj_model.body("gripper_palm").id
    np.testing.assert_allclose(robot.mj_model.body_subtreemass[palm], 0.9)
    tcp_in_flange = np.eye(4)
    tcp_in_flange[2, 3] = 0.10
    for q in random_configurations(robot, 20, seed=6):
        flange = arm.fk(q[:7])
        np.testing.assert_allclose(robot.fk(q, "flange"), flange, atol=1e-12)
        np.testing.assert_allclose(robot.fk(q), flange @ tcp_in_flange, atol=1e-12)
        # the fingers open along the flange's y axis
        left, right = robot.fk(q, "gripper_finger_left"), robot.fk(q, "gripper_finger_right")
        np.testing.assert_allclose(left[:3, 3] - right[:3, 3], (q[7] + q[8]) * flange[:3, 1], atol=1e-12)


def test_frames_are_inlined_for_pinocchio_with_their_rotation():
    """pinocchio drops MJCF <frame>s; `_inline_frames` composes a (rotated) frame into its bodies."""
    spec = mujoco.MjSpec.from_string("""
        <mujoco><compiler angle="radian" inertiafromgeom="false"/><worldbody>
          <body name="base"><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
            <site name="mount" pos="0.1 0.2 0.3" euler="0.3 -0.4 1.1"/></body>
        </worldbody></mujoco>""")
    tool = mujoco.MjSpec.from_string("""
        <mujoco><compiler angle="radian" inertiafromgeom="false"/><worldbody>
          <body name="link1" pos="0.05 0 0.02" euler="0.2 0.1 0">
            <joint name="j" axis="0 1 0"/><inertial pos="0 0 0.1" mass="1" diaginertia="1 1 1"/>
            <site name="tip" pos="0 0.1 0.2"/></body>
        </worldbody></mujoco>""")
    spec.attach(tool, site="mount", prefix="tool_")
    xml = spec.to_xml()
    assert "<frame" in xml
    model = mujoco.MjModel.from_xml_string(xml)
    pin_model = _pinocchio_model_from_text(_inline_frames(xml))
    pin_data = pin_model.createData()
    data = mujoco.MjData(model)
    for q in (0.0, 0.7, -2.0):
        data.qpos[0] = q
        mujoco.mj_kinematics(model, data)
        pin.framesForwardKinematics(pin_model, pin_data, np.array([q]))
        link, tip = model.body("tool_link1").id, model.site("tool_tip").id
        for name, xpos, xmat in (
            ("tool_link1", data.xpos[link], data.xmat[link]),
            ("tool_tip", data.site_xpos[tip], data.site_xmat[tip]),
        ):
            pose = pin_data.oMf[pin_model.getFrameId(name)]
            np.testing.assert_allclose(pose.translation, xpos, atol=1e-9)
            np.testing.assert_allclose(pose.rotation, xmat.reshape(3, 3), atol=1e-9)
