"""`MacroStepWrapper` on a stub env (the loop, the early end, the checks), and the spec of the
structured-policy wrappers: JSON data that `gymnasium.make(env.spec)` rebuilds."""

import json
import warnings

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import mg_envs  # noqa: F401  (registers the ids)
from mg_policies.common.macro_step import MacroStepWrapper
from mg_policies.wrappers import CEPAction, CEPVelocity, DirectOSC, IFlowGoal, ResidualOSC


class Counter(gym.Env):
    """Reward t at step t; the episode ends at step `end`."""

    observation_space = gym.spaces.Box(0.0, np.inf, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def __init__(self, end=7):
        self.end = end

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        return np.full(1, self.t, np.float32), float(self.t), self.t >= self.end, False, {"action": float(action[0])}


class Scale(MacroStepWrapper):
    """The agent sets the inner action once per agent step."""

    def __init__(self, env, inner_steps=3, gain=0.5):
        super().__init__(env, gym.spaces.Box(-1.0, 1.0, (1,), np.float32), inner_steps, {"gain": gain})
        self.gain, self.conditioned = gain, []

    def condition(self, action):
        self.conditioned.append(action.copy())
        self.inner = self.gain * action

    def inner_action(self, obs):
        return self.inner


def test_an_agent_step_runs_inner_steps_keeps_the_last_reward_and_stops_at_the_end():
    env = Scale(Counter(end=7), inner_steps=3)
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(np.array([2.0], np.float32))  # clipped to 1
    assert (obs[0], reward, terminated, info["action"]) == (3.0, 3.0, False, 0.5)  # step 3's, not 1 + 2 + 3
    env.step(np.array([-0.4], np.float32))
    obs, reward, terminated, _, _ = env.step(np.zeros(1, np.float32))
    assert (obs[0], reward, terminated) == (7.0, 7.0, True)  # the episode ended after one inner step
    np.testing.assert_array_equal(np.concatenate(env.conditioned), np.array([1.0, -0.4, 0.0], np.float32))


def test_checks_of_the_base():
    with pytest.raises(RuntimeError, match="reset"):
        Scale(Counter()).step(np.zeros(1, np.float32))
    with pytest.raises(ValueError, match="inner_steps must be an integer >= 1"):
        Scale(Counter(), inner_steps=0)
    with pytest.raises(TypeError, match="Scale's arguments must be plain JSON-like data"):
        Scale(Counter(), gain=np.float32(0.5))
    env = Scale(Counter())
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"indices \[0\]"):
        env.step(np.array([np.nan], np.float32))


@pytest.mark.parametrize(
    ("make", "kwargs"),
    [
        (lambda: CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=4, particles=20), 0),
        (lambda: IFlowGoal(gym.make("mg/S2VectorField-v0", shape="Sshape"), inner_steps=5, max_offset=0.2), None),
        (lambda: CEPVelocity(gym.make("mg/PuckHit-v0", reward="r2"), inner_steps=3, energies={"horizon": 0.2}), None),
        (lambda: ResidualOSC(gym.make("mg/PuckHit-v0"), inner_steps=3, particles=20, max_speed=0.5), None),
    ],
    ids=["CEPAction", "IFlowGoal", "CEPVelocity", "ResidualOSC"],
)
def test_wrapper_specs_are_json_and_rebuild_the_same_wrapper(make, kwargs):
    wrapped = make()
    document = json.loads(wrapped.spec.to_json())
    assert document["additional_wrappers"][-1]["kwargs"] == wrapped.spec.additional_wrappers[-1].kwargs
    rebuilt = gym.make(wrapped.spec)
    assert type(rebuilt) is type(wrapped) and rebuilt.spec.to_json() == wrapped.spec.to_json()
    first, _ = wrapped.reset(seed=3)
    again, _ = rebuilt.reset(seed=3)
    action = np.full(wrapped.action_space.shape, 0.3, np.float32)
    for key in first:
        np.testing.assert_array_equal(wrapped.step(action)[0][key], rebuilt.step(action)[0][key])


WRAPPERS = {
    "CEPAction": lambda: CEPAction(gym.make("mg/CageReach-v0", scene="one_obstacle"), inner_steps=4, particles=20),
    "IFlowGoal": lambda: IFlowGoal(gym.make("mg/S2VectorField-v0", shape="Sshape"), inner_steps=5, max_offset=0.2),
    "DirectOSC": lambda: DirectOSC(gym.make("mg/PuckHit-v0"), inner_steps=5),
    "CEPVelocity": lambda: CEPVelocity(gym.make("mg/PuckHit-v0", reward="r3"), inner_steps=5),
    "ResidualOSC": lambda: ResidualOSC(gym.make("mg/PuckHit-v0", reward="r2"), inner_steps=5),
}


@pytest.mark.parametrize("name", list(WRAPPERS))
def test_sb3s_checker_passes_on_the_wrappers_of_goal_envs_and_their_reward_is_compute_rewards(name):
    """SB3 takes a wrapper of a GoalEnv for a GoalEnv: an agent step's reward must be
    `compute_reward` of the goals it ends at (its last inner step's)."""
    env = WRAPPERS[name]()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version")
        sb3_check_env(env, warn=True)
    obs, _ = env.reset(seed=0)
    obs, reward, _, _, info = env.step(np.full(env.action_space.shape, 0.5, np.float32))
    assert reward == pytest.approx(float(env.compute_reward(obs["achieved_goal"], obs["desired_goal"], info)))


@pytest.mark.parametrize("name", list(WRAPPERS))
def test_torchrls_checker_passes_on_the_wrappers(name):
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    env = GymWrapper(WRAPPERS[name]())
    check_env_specs(env, seed=0)  # raises if a rollout's data leave the specs
    env.close()
