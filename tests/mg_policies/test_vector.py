"""N structured-policy envs stepped in lockstep (`mg_policies.vector`) give each env the
rollout its own wrapper gives alone: observations, rewards, ends and autoresets bitwise."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.vec_env import DummyVecEnv

import mg_envs  # noqa: F401
from mg_policies.vector import BatchedDummyVecEnv, Lockstep, SubprocBatchedVecEnv, make_batched
from mg_policies.wrappers import structured_wrapper

# (id, wrapper, env kwargs, agent steps): time limits short enough that episodes end inside an
# agent step and the vector env resets them
CASES = [
    ("mg/PuckHit-v0", "cep", {"reward": "r3", "max_episode_steps": 45}, 12),
    ("mg/CageReach-v0", "cep", {"scene": "cage_2", "max_episode_steps": 45}, 12),
    ("mg/PuckHit-v0", "direct-osc", {"max_episode_steps": 45}, 12),
    ("mg/PuckHit-v0", "residual-osc", {"max_episode_steps": 45}, 12),
    ("mg/S2VectorField-v0", "iflow-goal", {"max_episode_steps": 25}, 12),
]
N = 3


def assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id, wrapper, kwargs, steps", CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_a_batched_vector_env_steps_each_env_as_its_wrapper_alone(env_id, wrapper, kwargs, steps):
    vector = make_batched(env_id, N, wrapper, **kwargs)
    singles = [structured_wrapper(wrapper, gym.make(env_id, **kwargs)) for _ in range(N)]
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, N, *vector.single_action_space.shape))
    observations, _ = vector.reset(seed=7)
    for i, single in enumerate(singles):
        assert_same(single.reset(seed=7 + i)[0], {k: v[i] for k, v in observations.items()})
    ended, resets = np.zeros(N, bool), 0
    for action in actions.astype(np.float32):
        observations, rewards, terminated, truncated, _ = vector.step(action)
        for i, single in enumerate(singles):
            if ended[i]:  # gymnasium's next-step autoreset
                expected, reward, end = single.reset()[0], 0.0, (False, False)
                resets += 1
            else:
                expected, reward, *end, _ = single.step(action[i])
            assert_same(expected, {k: v[i] for k, v in observations.items()})
            assert rewards[i] == reward and (terminated[i], truncated[i]) == tuple(end)
        ended = terminated | truncated
    assert resets >= N  # every env's episode ended at least once inside the test


def test_the_sb3_vec_env_steps_as_sb3s_dummy_vec_env():
    """SB3's conventions (same-step reset, `terminal_observation`) over lockstep envs."""

    def make():
        env = structured_wrapper("cep", gym.make("mg/PuckHit-v0", reward="r3", max_episode_steps=35))
        return gym.wrappers.FlattenObservation(env)

    batched, plain = BatchedDummyVecEnv([lambda: Lockstep(make())] * N), DummyVecEnv([make] * N)
    assert steps_the_same(batched, plain, seed=3, steps=10) >= N


def steps_the_same(first, second, seed: int, steps: int) -> int:
    """Seed and reset two SB3 vec envs, step both with the same random actions and check the
    same observations, rewards, dones, info keys and terminal observations; the episodes ended."""
    for vec in (first, second):
        vec.seed(seed)
    assert_same(first.reset(), second.reset())
    rng, ends = np.random.default_rng(seed), 0
    for _ in range(steps):
        action = rng.uniform(-1, 1, (first.num_envs, *first.action_space.shape)).astype(np.float32)
        (obs_a, reward_a, done_a, info_a), (obs_b, reward_b, done_b, info_b) = first.step(action), second.step(action)
        assert_same(obs_a, obs_b)
        assert_same(reward_a, reward_b)
        assert_same(done_a, done_b)
        for a, b in zip(info_a, info_b):
            assert a.keys() == b.keys()
            if "terminal_observation" in a:
                assert_same(a["terminal_observation"], b["terminal_observation"])
                ends += 1
    return ends


def make_flat_puck_cep():
    env = structured_wrapper("cep", gym.make("mg/PuckHit-v0", reward="r3", max_episode_steps=35))
    return Lockstep(gym.wrappers.FlattenObservation(env))


def test_batched_groups_in_worker_processes_step_as_one_batched_vec_env():
    """Five envs in two processes (groups of 2 and 3): the same observations, rewards, dones,
    terminal observations and per-env attributes as one BatchedDummyVecEnv of all five."""
    stacked = SubprocBatchedVecEnv([make_flat_puck_cep] * 5, processes=2)
    single = BatchedDummyVecEnv([make_flat_puck_cep] * 5)
    try:
        assert [len(group) for group in stacked.groups] == [2, 3]
        assert steps_the_same(stacked, single, seed=11, steps=10) >= 5
        assert stacked.get_attr("inner_steps", indices=[4, 0]) == single.get_attr("inner_steps", indices=[4, 0])
        stacked.set_attr("probe", 3, indices=[1, 3])
        assert stacked.get_attr("probe", indices=[3, 1]) == [3, 3] and stacked.has_attr("inner_steps")
        assert stacked.env_method("get_wrapper_attr", "inner_steps") == [10] * 5
    finally:
        stacked.close()
        single.close()
    with pytest.raises(ValueError, match="processes must be an integer >= 1"):
        SubprocBatchedVecEnv([make_flat_puck_cep], processes=0)


def test_lockstep_needs_a_structured_policy_and_steps_only_with_its_vector_env():
    with pytest.raises(TypeError, match="structured-policy wrapper"):
        Lockstep(gym.make("mg/PuckHit-v0"))
    env = Lockstep(structured_wrapper("direct-osc", gym.make("mg/PuckHit-v0")))
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="inside its vector env"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(ValueError, match="num_envs"):
        make_batched("mg/PuckHit-v0", 0, "cep")
