"""The puck-hitting structured policies: CEP conditioned by ψ (Eq. 4.38) and residual OSC
(Eq. 4.37), against the direct baseline (Eq. 4.36)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import mg_envs  # noqa: F401
from mg_envs.puck_hit import scene
from mg_policies.cep.puck import GuidingVelocityCEP, PuckEnergies, tip_state
from mg_policies.wrappers import CEPVelocity, DirectOSC, ResidualOSC


def run(env, actions) -> tuple[int, float, float]:
    """(table contacts, least tip-puck distance, the puck's displacement) over the actions."""
    env.reset(seed=0)
    start, contacts, closest = env.unwrapped.puck_position(), 0, np.inf
    for action in actions:
        _, _, terminated, truncated, info = env.step(action)
        contacts += info["table_contact"]
        closest = min(closest, info["tip_puck_distance"])
        if terminated or truncated:
            break
    return contacts, closest, float(np.linalg.norm(env.unwrapped.puck_position() - start))


def test_untrained_cep_brings_the_mallet_to_the_puck_and_moves_it_without_touching_the_table():
    env = CEPVelocity(gym.make("mg/PuckHit-v0", reward="r2"))
    contacts, closest, moved = run(env, [np.zeros(3, np.float32)] * 150)  # 6 s
    assert contacts == 0
    assert closest < scene.PUCK_RADIUS + scene.MALLET_RADIUS  # the mallet's cap reached the puck
    assert moved > 0.01


@pytest.mark.slow  # end to end, tens of seconds: .ci/run's second pass
def test_random_velocities_never_touch_the_table_with_cep_and_do_without_it():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (300, 3)).astype(np.float32)
    actions[:, 2] = -1.0  # the agent asks for the table
    assert run(CEPVelocity(gym.make("mg/PuckHit-v0")), actions)[0] == 0
    assert run(ResidualOSC(gym.make("mg/PuckHit-v0")), actions)[0] > 0
    assert run(DirectOSC(gym.make("mg/PuckHit-v0")), actions)[0] > 0


def test_cep_tracks_the_agents_velocity_away_from_the_puck():
    """Far from the puck's α-ball the attractor adds at most k·α; the tip follows ψ upwards."""
    env = CEPVelocity(gym.make("mg/PuckHit-v0"), max_speed=0.5)
    env.reset(seed=0)
    start = env.unwrapped.tip_pose()[:3, 3]
    for _ in range(20):
        env.step(np.array([0.0, 0.0, 1.0], np.float32))
    rise = env.unwrapped.tip_pose()[2, 3] - start[2]
    energies = PuckEnergies()
    pull = energies.attractor_gain * energies.attractor_alpha
    assert 0.5 * 0.8 - pull < rise / 0.8 < 0.5 + 0.05  # 20 agent steps of 0.04 s


def test_the_clearance_points_and_their_jacobians_agree_with_finite_differences():
    env = gym.make("mg/PuckHit-v0").unwrapped
    env.reset(seed=0)
    robot, q = env.robot, env.q + np.array([0.0, 0.3, 0.0, 0.2, 0.0, -0.2, 0.0])
    qdot = np.linspace(-0.5, 0.5, 7)
    state = tip_state(robot, env.tip_offset, q, qdot, 0.0)
    np.testing.assert_allclose(state.position, (robot.fk(q) @ env.tip_offset)[:3, 3], atol=1e-12)
    eps = 1e-6
    later = tip_state(robot, env.tip_offset, q + eps * qdot, qdot, 0.0)
    np.testing.assert_allclose((later.distances - state.distances) / eps, state.distance_rates, atol=1e-5)
    above = state.distances[-1]  # the tip, over the table: its height over the top, less its margin
    assert above == pytest.approx(state.position[2] - scene.TABLE_TOP)
    np.testing.assert_allclose((later.position - state.position) / eps, state.velocity, atol=1e-5)


@pytest.mark.slow  # end to end, several seconds: .ci/run's second pass
def test_cep_keeps_the_mallet_off_the_tables_side_and_top_wherever_the_agent_drives_it():
    """Bounding only the height over the table's footprint let the mallet dive beside the table
    and strike its side (57 contact steps for these actions)."""
    for actions in ([(-1, 0, -1)] * 60 + [(1, 0, 0)] * 60, [(0, 1, -1)] * 60 + [(0, -1, 0)] * 60):
        contacts, _, _ = run(CEPVelocity(gym.make("mg/PuckHit-v0")), np.array(actions, np.float32))
        assert contacts == 0


def test_the_mallets_points_with_the_margin_cover_its_capsule():
    """With only its middle and tip the mallet's side between them struck the table's edge."""
    from mg_policies.cep.puck import MALLET_POINTS

    length = scene.MALLET_LENGTH - scene.MALLET_RADIUS  # the flange to the tip
    centres = np.array(MALLET_POINTS) * length
    reach = scene.MALLET_RADIUS + PuckEnergies().table_margin
    # the capsule's surface from the first point to the tip: radius r around the axis
    along = np.linspace(centres[0], length, 400)
    gaps = np.min(np.hypot(along[:, None] - centres[None, :], scene.MALLET_RADIUS), axis=1)
    assert gaps.max() <= reach
    assert centres[0] <= 0.051 + 0.045 - scene.FLANGE_Z  # the first point inside link 7's flange sphere reach


def test_the_table_distance_is_the_boxs():
    from mg_policies.cep.puck import TABLE_BOX_CENTER, TABLE_BOX_HALF, table_distance

    above = TABLE_BOX_CENTER + [0.1, 0.0, TABLE_BOX_HALF[2] + 0.05]
    beside = TABLE_BOX_CENTER - [TABLE_BOX_HALF[0] + 0.03, 0.0, 0.0]
    corner = TABLE_BOX_CENTER + TABLE_BOX_HALF + [0.03, 0.04, 0.0]
    distance, direction = table_distance(np.array([above, beside, corner]))
    np.testing.assert_allclose(distance, [0.05, 0.03, 0.05])
    np.testing.assert_allclose(direction, [[0, 0, 1], [-1, 0, 0], [0.6, 0.8, 0]])


def test_the_guide_heads_for_the_puck_and_never_down_through_the_table():
    guide = GuidingVelocityCEP(max_speed=1.0, seed=0)
    puck = np.array([0.7, 0.0, scene.TABLE_TOP + scene.PUCK_HALF_HEIGHT])
    tip = np.array([0.4, 0.0, 0.4])
    energies = PuckEnergies()
    goal = tip + energies.attractor_alpha * np.array([0.3, 0.0, -0.22]) / np.hypot(0.3, 0.22)  # truncated
    expected = energies.attractor_gain * (goal - tip)
    np.testing.assert_allclose(guide.velocity(tip, puck), expected, atol=0.1)
    clearance = scene.TABLE_TOP + scene.MALLET_RADIUS + PuckEnergies().table_margin
    low = np.array([0.5, 0.0, clearance + 0.001])
    assert low[2] + PuckEnergies().horizon * guide.velocity(low, puck)[2] >= clearance - 1e-12


def test_the_checkers_pass_and_bad_uses_are_rejected():
    env = ResidualOSC(gym.make("mg/PuckHit-v0"), inner_steps=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        check_env(env, skip_render_check=True)
        check_env(CEPVelocity(gym.make("mg/PuckHit-v0"), inner_steps=3), skip_render_check=True)
    for wrapper in (CEPVelocity, ResidualOSC):
        with pytest.raises(TypeError, match="drives mg/PuckHit-v0"):
            wrapper(gym.make("mg/CageReach-v0"))
    with pytest.raises(ValueError, match="max_speed must be a finite number > 0"):
        CEPVelocity(gym.make("mg/PuckHit-v0"), max_speed=0.0)
    with pytest.raises(TypeError, match="unexpected keyword"):
        CEPVelocity(gym.make("mg/PuckHit-v0"), energies={"horizn": 0.1})


def test_cep_keeps_the_mallet_above_the_tables_top_even_beside_the_table():
    """The mallet's points are bounded by the top's plane, not by the box: beside the table the
    box's distance let the mallet sink below the top, next to the table's side."""
    env = CEPVelocity(gym.make("mg/PuckHit-v0"))
    env.reset(seed=0)
    lowest = np.inf
    for _ in range(80):  # towards the arm's base and down, past the table's near side
        env.step(np.array([-1.0, 0.0, -1.0], np.float32))
        tip = env.unwrapped.tip_pose()[:3, 3]
        lowest = min(lowest, tip[2])
    assert tip[0] < scene.TABLE_CENTER[0] - scene.TABLE_HALF[0]  # it did leave the table's footprint
    assert lowest > scene.TABLE_TOP + scene.MALLET_RADIUS
