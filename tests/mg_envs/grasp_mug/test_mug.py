"""Procedural mugs: the analytic SDF against MuJoCo's distances, the pieces' physics, the family."""

import dataclasses

import mujoco
import numpy as np
import pytest

from mg_envs.grasp_mug.family import mug_family, split
from mg_envs.grasp_mug.mug import MugShape

MUGS = [MugShape(), MugShape(handle_style="square", handle_azimuth=2.0), *mug_family(4, seed=3)]


def mug_with_probe(mug: MugShape, probe_radius: float = 1e-3):
    spec = mujoco.MjSpec()
    names = mug.add_geoms(spec.worldbody.add_body(name="mug"))
    probe = spec.worldbody.add_body(name="probe", mocap=True)
    probe.add_geom(name="probe", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[probe_radius, 0, 0], contype=0, conaffinity=0)
    model = spec.compile()
    return model, mujoco.MjData(model), [model.geom(name).id for name in names], model.geom("probe").id


@pytest.mark.parametrize("mug", MUGS, ids=range(len(MUGS)))
def test_the_analytic_sdf_equals_mujocos_distance_outside_the_mug(mug):
    model, data, geoms, probe = mug_with_probe(mug)
    rng = np.random.default_rng(0)
    reach = mug.bounding_radius() + 0.02
    points = np.array([0.0, 0.0, mug.height / 2]) + rng.uniform(-1, 1, (300, 3)) * [reach, reach, mug.height / 2 + 0.02]
    sdf = mug.sdf(points)
    outside = sdf > 2e-3  # the probe's radius and a margin
    assert outside.sum() > 200 and (~outside).sum() > 0
    fromto = np.zeros(6)
    for point, distance in zip(points[outside], sdf[outside]):
        data.mocap_pos[0] = point
        mujoco.mj_forward(model, data)
        measured = min(mujoco.mj_geomDistance(model, data, probe, geom, 0.5, fromto) for geom in geoms) + 1e-3
        assert measured == pytest.approx(distance, abs=1e-6)


def test_the_sdf_is_negative_in_the_material_and_positive_in_the_cavity_and_the_handles_hole():
    mug = MugShape()
    wall = [mug.radius - mug.wall_thickness / 2, 0.0, 0.05]
    base = [0.0, 0.0, mug.base_thickness / 2]
    cavity = [0.0, 0.0, 0.05]
    hole = [mug.radius + mug.handle_reach / 2, 0.0, (mug.handle_top + mug.handle_bottom) / 2]
    handle = mug.handle_path()[len(mug.handle_path()) // 2]
    sdf = mug.sdf(np.array([wall, base, cavity, hole, handle]))
    assert sdf[0] == pytest.approx(-mug.wall_thickness / 2) and sdf[1] == pytest.approx(-mug.base_thickness / 2)
    assert sdf[2] == pytest.approx(mug.radius - mug.wall_thickness, abs=1e-3)  # the inner polygon's apothem
    assert sdf[3] > 0.005 and sdf[4] == pytest.approx(-mug.handle_thickness)


def test_a_dropped_mug_stands_and_holds_a_ball():
    mug = mug_family(1, seed=5)[0]
    spec = mujoco.MjSpec()
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    body = spec.worldbody.add_body(name="mug", pos=[0, 0, 0.01])
    body.add_freejoint()
    mug.add_geoms(body)
    ball = spec.worldbody.add_body(name="ball", pos=[0.005, 0, mug.height + 0.03])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.01, 0, 0], mass=0.01)
    model = spec.compile()
    data = mujoco.MjData(model)
    assert model.body("mug").mass[0] == pytest.approx(mug.mass, rel=0.1)  # overlaps of pieces counted twice
    for _ in range(1500):  # 3 s
        mujoco.mj_step(model, data)
    mug_pose, ball_position = data.body("mug"), data.body("ball").xpos
    assert mug_pose.xpos[2] == pytest.approx(0.0, abs=2e-3) and mug_pose.xmat[8] > 0.999  # upright on the floor
    assert ball_position[2] < mug.height and np.hypot(*ball_position[:2] - mug_pose.xpos[:2]) < mug.radius


def test_the_family_is_deterministic_extends_and_splits_a_fifth_out():
    assert mug_family(6, seed=1) == mug_family(6, seed=1)
    assert mug_family(10, seed=1)[:6] == mug_family(6, seed=1)
    assert mug_family(6, seed=1) != mug_family(6, seed=2)
    train, held_out = split(mug_family(20, seed=1))
    assert held_out == [4, 9, 14, 19] and len(train) == 16
    styles = {mug.handle_style for mug in mug_family(20, seed=1)}
    assert styles == {"round", "square"}


def test_bad_dimensions_are_rejected():
    with pytest.raises(ValueError, match="handle_style"):
        MugShape(handle_style="loop")
    with pytest.raises(ValueError, match="within the wall's height"):
        MugShape(handle_top=0.2)
    with pytest.raises(ValueError, match="wall_thickness < radius"):
        dataclasses.replace(MugShape(), wall_thickness=0.05)
