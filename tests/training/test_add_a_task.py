"""The docs' guide "Adding a task" (docs/guides/adding-a-task.md), followed step by step with its
own files: one folder (`mg_envs/walk_home/`: env.py and task.py) and one line (the declaration
module in `mg_envs.TASK_MODULES`) put the task in gymnasium's registry, `mg list` and
`mg record --policy`, and its declaration passes its checks.

The folder is written to a temporary overlay of the `mg_envs` package (its `__path__`), not into
the checkout."""

import re
from pathlib import Path

import gymnasium as gym
import pytest

import mg_envs
from mg_envs import task as declarations
from training.cli import main

GUIDE = Path(__file__).resolve().parents[2] / "docs" / "guides" / "adding-a-task.md"


def guide_files() -> dict[str, str]:
    """The guide's file blocks (```py title="path"), by path."""
    return dict(re.findall(r'^```py title="([^"]+)"\n(.*?)^```', GUIDE.read_text(), re.S | re.M))


@pytest.fixture
def walk_home(tmp_path, monkeypatch):
    """Step 1 and 2 of the guide: the task's folder with its env, its declaration and an
    `__init__.py`, in an overlay of mg_envs; the declaration's module name."""
    files = guide_files()
    for path in ("mg_envs/walk_home/env.py", "mg_envs/walk_home/task.py"):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text(files[path])
    (tmp_path / "mg_envs" / "walk_home" / "__init__.py").write_text('"""The guide\'s throwaway task."""\n')
    monkeypatch.setattr(mg_envs, "__path__", [*mg_envs.__path__, str(tmp_path / "mg_envs")])
    line = re.findall(r'"(mg_envs\.[\w.]+)",', files["mg_envs/__init__.py"])[-1]  # step 3: the line it adds
    yield line
    gym.registry.pop("mg/WalkHome-v0", None)
    declarations._DECLARED.pop("mg/WalkHome-v0", None)


def test_one_folder_and_one_line_add_a_task_to_the_registry_mg_list_and_mg_record(
    walk_home, tmp_path, monkeypatch, capsys
):
    assert walk_home == "mg_envs.walk_home.task"
    monkeypatch.setattr(mg_envs, "TASK_MODULES", (*mg_envs.TASK_MODULES, walk_home))
    declarations.register_tasks(mg_envs.TASK_MODULES[-1:])  # what `import mg_envs` does with the new line

    assert gym.spec("mg/WalkHome-v0").max_episode_steps == 100
    declarations.task_of("mg/WalkHome-v0").check()  # the env's docstring sections, the policy imports
    main(["list"])
    assert "mg/WalkHome-v0" in capsys.readouterr().out.split()
    out = tmp_path / "walk.gif"
    main(["record", "mg/WalkHome-v0", "--policy", "walk-home", "--out", str(out), "--size", "32"])
    assert "walk-home in mg/WalkHome-v0: succeeded" in capsys.readouterr().out
    assert out.is_file() and out.with_suffix(".png").is_file()
