"""The hyperparameter `curriculum`: env arguments moved from a first value to the run's own over
its first steps, set in every env through `set_curriculum`; malformed ones are usage errors."""

import gymnasium as gym
import numpy as np
import pytest

import mg_envs  # noqa: F401  (registers the ids)
from mg_envs.se2_peg.env import SE2PegEnv
from mg_envs.se2_peg.scene import hole_mouth
from training.cli import main
from training.train.curriculum import curriculum_values

PEG = {"wall_shift": 0.03, "wall_turn": 0.08}


def test_values_move_in_even_steps_and_end_exactly_at_the_runs_arguments():
    curriculum = {"from": {"wall_shift": 0.0, "wall_turn": 0.0}, "steps": 1000}
    assert curriculum_values(curriculum, PEG, 0) == {"wall_shift": 0.0, "wall_turn": 0.0}
    assert curriculum_values(curriculum, PEG, 505) == pytest.approx({"wall_shift": 0.015, "wall_turn": 0.04})
    assert curriculum_values(curriculum, PEG, 509) == curriculum_values(curriculum, PEG, 500)  # 100 increments
    assert curriculum_values(curriculum, PEG, 1000) == PEG and curriculum_values(curriculum, PEG, 10**6) == PEG


def test_the_peg_draws_its_walls_within_the_curriculums_range_and_keeps_its_observation():
    env = gym.make("mg/SE2Peg-v0", **PEG)
    inner = env.unwrapped
    inner.set_curriculum(wall_shift=0.0, wall_turn=0.0)
    observation, _ = env.reset(seed=3)
    assert observation["observation"].shape == (18,)  # the hole's pose stays observed
    np.testing.assert_allclose(inner.goal_pose, inner.nominal_goal_pose, atol=1e-12)
    inner.set_curriculum(wall_shift=0.01, wall_turn=0.02)
    shifts, turns = [], []
    for seed in range(20):
        env.reset(seed=seed)
        shifts.append(np.abs(inner.hole_pose()[:2, 2] - hole_mouth()).max())  # turned about the mouth
        turns.append(abs(np.arctan2(inner.wall_pose[1, 0], inner.wall_pose[0, 0])))
    assert 0.005 < max(shifts) <= 0.01 and 0.01 < max(turns) <= 0.02
    with pytest.raises(ValueError, match="need 0 <= wall_shift <= 0.03 and 0 <= wall_turn <= 0.08"):
        inner.set_curriculum(wall_shift=0.05, wall_turn=0.0)
    env.close()


def test_a_run_sets_the_curriculum_in_its_env_as_it_goes(tmp_path, monkeypatch):
    calls = []
    original = SE2PegEnv.set_curriculum

    def record(self, wall_shift=None, wall_turn=None):
        calls.append((wall_shift, wall_turn))
        original(self, wall_shift, wall_turn)

    monkeypatch.setattr(SE2PegEnv, "set_curriculum", record)
    curriculum = '{"curriculum": {"from": {"wall_shift": 0.0}, "steps": 40}, "learning_starts": 10, "batch_size": 8}'
    main(["train", "mg/SE2Peg-v0", "--algo", "sac", "--env-kwargs", '{"wall_shift": 0.03, "max_episode_steps": 30}',
          "--hyperparameters", curriculum, "--timesteps", "60", "--out", str(tmp_path / "run")])  # fmt: skip
    shifts = [shift for shift, _ in calls]
    assert shifts[:2] == [0.0, 0.0]  # the check's env, then the run's before its first reset
    assert shifts == sorted(shifts) and shifts[-1] == 0.03 and len(set(shifts)) > 10


@pytest.mark.parametrize(
    "curriculum, message",
    [
        ('{"from": {"wall_shift": 0.0}}', 'curriculum must be {"from": {ARG: value}, "steps": N}'),
        ('{"from": {"wall_shift": 0.0}, "steps": 0}', "curriculum steps must be an integer >= 1, got 0"),
        ('{"from": {"wall_turn": 0.0}, "steps": 10}', "the run's --env-kwargs set no 'wall_turn'"),
        ('{"from": {"wall_shift": "a"}, "steps": 10}', "curriculum 'wall_shift' moves between numbers"),
        ('{"from": {"wall_shift": 0.5}, "steps": 10}', "need 0 <= wall_shift <= 0.03"),
    ],
)
def test_a_malformed_curriculum_is_a_usage_error_before_the_run(curriculum, message, tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "mg/SE2Peg-v0", "--algo", "sac", "--env-kwargs", '{"wall_shift": 0.03}',
              "--hyperparameters", f'{{"curriculum": {curriculum}}}', "--timesteps", "10",
              "--out", str(tmp_path / "run")])  # fmt: skip
    assert exit_.value.code == 2 and message in capsys.readouterr().err and not (tmp_path / "run").exists()


def test_an_env_without_set_curriculum_takes_none(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["train", "mg/PuckHit-v0", "--algo", "sac", "--env-kwargs", '{"max_episode_steps": 30}',
              "--hyperparameters", '{"curriculum": {"from": {"max_episode_steps": 10}, "steps": 10}}',
              "--timesteps", "10", "--out", str(tmp_path / "run")])  # fmt: skip
    assert exit_.value.code == 2 and "PuckHitEnv takes none (it has no set_curriculum)" in capsys.readouterr().err
