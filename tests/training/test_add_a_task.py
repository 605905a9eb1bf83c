"""The docs' guide "Adding a task", followed step by step: one folder (an env and its `task.py`)
and one line (the declaration module in `mg_envs.TASK_MODULES`) put a task in gymnasium's
registry, `mg list` and `mg record --policy`."""

import gymnasium as gym
import pytest

import mg_envs
from mg_envs import task as declarations
from training.cli import main

ENV = '''import gymnasium as gym
import numpy as np


class WalkHomeEnv(gym.Env):
    """A point on a line walks to the origin (the guide's throwaway task).

    ## Action Space
    `Box(-1, 1, (1,), float32)`: the step, in units of `speed`.

    ## Observation Space
    `Box(-10, 10, (1,), float64)`: the position.

    ## Rewards
    Minus the distance to the origin.

    ## Starting State
    A position drawn uniformly in [-5, 5].

    ## Episode End
    Success within 0.1 of the origin (terminated); the time limit truncates.

    ## Arguments
    `speed` (per step), `render_mode` ("rgb_array"), `width`, `height`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    control_dt = 0.1

    def __init__(self, speed=0.5, render_mode=None, width=64, height=64):
        self.speed, self.render_mode, self.size = speed, render_mode, (height, width)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.observation_space = gym.spaces.Box(-10.0, 10.0, (1,), np.float64)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-5.0, 5.0, 1)
        return self.x.copy(), {"success": False}

    def step(self, action):
        self.x = np.clip(self.x + self.speed * np.asarray(action, dtype=float), -10.0, 10.0)
        success = bool(abs(self.x[0]) < 0.1)
        return self.x.copy(), -float(abs(self.x[0])), success, False, {"success": success}

    def render(self):
        frame = np.zeros((*self.size, 3), np.uint8)
        frame[:, int((self.x[0] + 10.0) / 20.0 * (self.size[1] - 1))] = 255
        return frame


def walk_home(env, seed):
    return lambda obs: np.clip(-obs / env.unwrapped.speed, -1.0, 1.0).astype(np.float32)
'''

TASK = '''
from mg_envs.task import Task

TASK = Task(
    id="mg/WalkHome-v0",
    entry_point="mg_walk_home.env:WalkHomeEnv",
    max_episode_steps=100,
    summary="a point on a line walks to the origin",
    policies={"walk-home": "mg_walk_home.env:walk_home"},
)
'''


@pytest.fixture
def walk_home_folder(tmp_path, monkeypatch):
    """Step 1 of the guide: the task's folder (on the path, as a folder of mg_envs would be)."""
    folder = tmp_path / "mg_walk_home"
    folder.mkdir()
    (folder / "__init__.py").write_text('"""The guide\'s throwaway task."""\n')
    (folder / "env.py").write_text(ENV)
    (folder / "task.py").write_text(TASK)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield "mg_walk_home.task"
    gym.registry.pop("mg/WalkHome-v0", None)
    declarations._DECLARED.pop("mg/WalkHome-v0", None)


def test_one_folder_and_one_line_add_a_task_to_the_registry_mg_list_and_mg_record(
    walk_home_folder, tmp_path, monkeypatch, capsys
):
    # step 2, the one line: the declaration module joins mg_envs.TASK_MODULES, which is registered
    monkeypatch.setattr(mg_envs, "TASK_MODULES", (*mg_envs.TASK_MODULES, walk_home_folder))
    declarations.register_tasks(mg_envs.TASK_MODULES[-1:])

    assert gym.spec("mg/WalkHome-v0").max_episode_steps == 100
    declarations.task_of("mg/WalkHome-v0").check()
    main(["list"])
    assert "mg/WalkHome-v0" in capsys.readouterr().out.split()
    out = tmp_path / "walk.gif"
    main(["record", "mg/WalkHome-v0", "--policy", "walk-home", "--out", str(out), "--size", "32"])
    assert "walk-home in mg/WalkHome-v0: succeeded" in capsys.readouterr().out
    assert out.is_file() and out.with_suffix(".png").is_file()
