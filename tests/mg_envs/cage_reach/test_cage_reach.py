"""`mg/CageReach-v0`: scenes, starts, success, collisions and the GoalEnv reward contract."""

import json

import gymnasium as gym
import numpy as np
import pytest

from mg_envs.cage_reach import scene_generator as cage_scenes
from mg_envs.cage_reach.env import HOME, START_SPREAD, CageReachEnv
from mg_envs.cage_reach.scenes import BUNDLED_SCENES, load_scene, reach_sphere
from mg_envs.errors import SceneError
from mg_envs.robots import load_robot


def test_committed_scene_files_are_what_the_generator_makes(tmp_path):
    cage_scenes.write(tmp_path)
    for name in BUNDLED_SCENES:
        assert (tmp_path / f"{name}.json").read_text() == (cage_scenes.SCENE_DIR / f"{name}.json").read_text()


def test_scenes_grow_harder_and_cage_2_has_62_spheres():
    counts = [len(load_scene(name).obstacles) for name in BUNDLED_SCENES]
    assert counts == sorted(counts) and counts[0] == 1 and counts[-1] == 62


@pytest.mark.parametrize("name", BUNDLED_SCENES)
def test_straight_line_from_start_to_target_collides(name):
    """The flange's collision sphere, moved straight from the start to the target, hits an obstacle."""
    scene = load_scene(name)
    robot = load_robot("iiwa14")
    flange_radius = robot.spheres.radii[list(robot.spheres.body_names).index("link7")]
    start, target = cage_scenes.START_FLANGE, scene.target_position
    t = np.linspace(0.0, 1.0, 200)[:, None]
    segment = start + t * (target - start)
    hits = [np.linalg.norm(segment - o.center, axis=1).min() < o.radius + flange_radius for o in scene.obstacles]
    assert any(hits)


@pytest.mark.parametrize("name", BUNDLED_SCENES)
def test_most_start_draws_are_clear_so_every_seed_finds_a_start(name):
    env = CageReachEnv(scene=name)
    rng = np.random.default_rng(0)
    draws = np.clip(HOME + rng.uniform(-START_SPREAD, START_SPREAD, (300, 7)), env.robot.q_lower, env.robot.q_upper)
    assert np.mean([env._clear_of_obstacles(q) for q in draws]) > 0.5


@pytest.mark.parametrize("name", BUNDLED_SCENES)
def test_starts_are_collision_free_and_clear_of_obstacles(name):
    env = CageReachEnv(scene=name)
    for seed in range(10):
        env.reset(seed=seed)
        assert not env.robot_in_contact()
        assert env._clear_of_obstacles(env.q)
        assert np.linalg.norm(env.robot.fk(env.q)[:3, 3] - cage_scenes.START_FLANGE) < 0.3


@pytest.mark.parametrize("goal", ["position", "pose"])
def test_reward_matches_compute_reward_batched(goal):
    env = gym.make("mg/CageReach-v0", goal=goal)
    obs, _ = env.reset(seed=1)
    achieved, desired, rewards = [], [], []
    for _ in range(5):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        assert reward == env.unwrapped.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)
        achieved.append(obs["achieved_goal"])
        desired.append(obs["desired_goal"])
        rewards.append(reward)
    batched = env.unwrapped.compute_reward(np.array(achieved), np.array(desired), [{}] * 5)
    np.testing.assert_allclose(batched, rewards)
    assert np.all(0 < batched) and np.all(batched <= 1)


def test_observation_and_outcome_follow_a_state_set_from_outside():
    """The flange pose is memoised per configuration: writing the joints straight into
    MuJoCo's data must still move the observed flange, the reward and the distance."""
    env = CageReachEnv(scene="one_obstacle", goal="pose")
    env.reset(seed=0)
    before = env._get_obs()["observation"][14:17]
    q = env.q + 0.1
    env.data.qpos[env.qpos_ids] = q
    obs, reward, info = env._get_obs(), *env._get_reward(None)
    flange = env.robot.fk(q)
    np.testing.assert_allclose(obs["observation"][14:17], flange[:3, 3], atol=1e-12)
    assert np.linalg.norm(obs["observation"][14:17] - before) > 0.01
    assert info["distance"] == pytest.approx(np.linalg.norm(flange[:3, 3] - env.scene.target_position), abs=1e-12)
    assert reward == env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)


@pytest.mark.parametrize("goal", ["position", "pose"])
def test_success_at_the_target_pose(goal):
    env = CageReachEnv(scene="one_obstacle", goal=goal)
    env.reset(seed=0)
    q = collision_free_goal_configuration(env)
    assert q is not None
    info = env.evaluate()
    assert info["success"] and info["is_success"] and not info["collision"]
    target = env.robot.fk(q)
    target[:3, 3] += [0.0, 0.0, 0.02]
    env.set_robot_state(env.robot.inverse_kinematics(target, q)[0])
    assert not env.evaluate()["success"]


def collision_free_goal_configuration(env, restarts=100, seed=0):
    """A configuration at the target (pose or position) whose collision spheres clear every
    obstacle and whose geoms touch nothing, from seeded random-restart IK, or None."""
    rng = np.random.default_rng(seed)
    target = np.eye(4)
    target[:3, :3], target[:3, 3] = env.scene.target_rotation, env.scene.target_position
    for _ in range(restarts):
        start = rng.uniform(0.9 * env.robot.q_lower, 0.9 * env.robot.q_upper)
        q, error = env.robot.inverse_kinematics(target, start, position_only=env.goal == "position", iterations=100)
        if error < 1e-5 and env._clear_of_obstacles(q, clearance=0.0):
            env.set_robot_state(q)
            if not env.robot_in_contact():
                return q
    return None


@pytest.mark.parametrize("goal", ["position", "pose"])
@pytest.mark.parametrize("name", BUNDLED_SCENES)
def test_every_scene_has_a_collision_free_goal_configuration(name, goal):
    env = CageReachEnv(scene=name, goal=goal)
    env.reset(seed=0)
    q = collision_free_goal_configuration(env)
    assert q is not None
    assert env.evaluate()["success"]


def test_driving_into_an_obstacle_ends_the_episode_with_a_physical_contact():
    env = CageReachEnv(scene="one_obstacle")
    env.reset(seed=0)
    flange = env.robot.fk(env.q)[:3, 3]
    scene = {
        "obstacles": [{"center": (flange + [0.0, 0.0, -0.2]).tolist(), "radius": 0.1}],
        "target": {"position": [0.55, -0.3, 0.3]},
    }
    env = CageReachEnv(scene=scene)
    env.reset(seed=0)
    goal = env.q + np.array([0.0, 0.4, 0.0, -0.4, 0.0, 0.0, 0.0])  # straight down through the sphere
    for _ in range(1000):
        action = np.clip((25 * (goal - env.q) - 10 * env.qdot) / env.max_joint_acceleration, -1, 1)
        _, _, terminated, truncated, info = env.step(action)
        if terminated:
            break
    assert terminated and info["collision"] and not info["diverged"]
    touching = env.robot_contacts_with(env.geom_mask(env.obstacle_geoms))
    robot_geom_names = {env.model.geom(g).name for g in env.robot_geoms}
    assert touching and all(robot in robot_geom_names and other == "obstacle_0" for robot, other in touching)
    depths = [-c.dist for c in env.data.contact if env.obstacle_geoms[0] in c.geom]
    assert depths and max(depths) < 0.01  # touching, not passing through


def test_user_scene_from_a_json_file(tmp_path):
    path = tmp_path / "mine.json"
    path.write_text(
        json.dumps(
            {"obstacles": [{"center": [0.4, 0.3, 1.0], "radius": 0.05}], "target": {"position": [0.6, -0.3, 0.45]}}
        )
    )
    env = CageReachEnv(scene=str(path))
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs["desired_goal"], [0.6, -0.3, 0.45])
    assert len(env.obstacle_geoms) == 1


@pytest.mark.parametrize(
    ("scene", "message"),
    [
        ("cage_3", "must be one of"),
        ({"obstacles": []}, "keys 'obstacles' and 'target'"),
        (
            {"obstacles": [{"center": [0, 0], "radius": 0.1}], "target": {"position": [0.5, 0, 0.5]}},
            r"obstacles\[0\].center",
        ),
        (
            {"obstacles": [{"center": [0, 0, 1], "radius": -1}], "target": {"position": [0.5, 0, 0.5]}},
            r"obstacles\[0\].radius",
        ),
        ({"obstacles": [], "target": {"position": [0.5, 0, "x"]}}, "target.position"),
        ({"obstacles": [], "target": {"position": [0.5, 0, 0.5]}, "walls": []}, "unknown keys"),
        ({"obstacles": [], "target": {"position": [5.0, 0, 0.5]}}, "out of reach"),
        ({"obstacles": [], "target": {"position": [1.25, 0, 0.5]}}, r"out of reach: 1.258 m .* reaches 0.946 m"),
        ({"obstacles": [], "target": {"position": [0.5, 0, -0.05]}}, "not above the floor"),
        (
            {"obstacles": [{"center": [0.5, 0.05, 0.5], "radius": 0.1}], "target": {"position": [0.5, 0, 0.5]}},
            r"inside obstacles\[0\]",
        ),
    ],
)
def test_bad_scenes_are_rejected_with_a_clear_error(scene, message):
    with pytest.raises(ValueError, match=message):
        CageReachEnv(scene=scene)


def test_numpy_scalars_are_numbers_in_a_scene():
    obstacle = {"center": [0.4, 0.3, 1.0], "radius": np.float32(0.05)}
    scene = {"obstacles": [obstacle], "target": {"position": [0.5, 0, 0.5]}}
    assert load_scene(scene).obstacles[0].radius == pytest.approx(0.05)
    scene["obstacles"][0]["radius"] = np.True_
    with pytest.raises(SceneError, match="radius must be a positive number"):
        load_scene(scene)


def test_the_reach_sphere_is_the_straight_arm_from_the_shoulder():
    shoulder, reach = reach_sphere(load_robot("iiwa14"))
    np.testing.assert_allclose(shoulder, [0, 0, 0.36], atol=1e-12)  # public iiwa 14 link lengths
    assert reach == pytest.approx(0.42 + 0.40 + 0.126)
    assert CageReachEnv(scene={"obstacles": [], "target": {"position": [0.0, 0.0, 0.36 + 0.94]}}).scene


def test_bad_json_file_is_rejected(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(SceneError, match="not valid JSON"):
        load_scene(str(path))
