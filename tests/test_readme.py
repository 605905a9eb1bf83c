"""The README's Python examples run as written and print what the README says they print."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_examples_run_in_order_and_reach_their_goals(tmp_path, monkeypatch):
    """One namespace for all blocks, as a reader pasting them into one session; the CEP
    episode reaches the target without collision, the S² field policy reaches the goal and the
    peg's field inserts the peg without contact, the pouring field pours all 4 balls."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))  # the peg and pour demonstrations
    blocks = python_blocks()
    assert len(blocks) >= 4
    namespace: dict = {}
    printed = {}
    for block in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(block, str(README), "exec"), namespace)
        printed[block] = out.getvalue().split()
    cep_episode = next(b for b in blocks if "cep_policy(env" in b)
    s2_policy = next(b for b in blocks if "FieldPolicy(" in b)
    assert printed[cep_episode] == ["True", "False"]  # success, collision
    assert printed[s2_policy] == ["True"]
    peg_episode = next(b for b in blocks if "ArmFieldPolicy(field, env)" in b)
    assert printed[peg_episode] == ["True", "False"]  # success, collision
    pour_episode = next(b for b in blocks if 'gym.make("mg/SE3Pour-v0"' in b)
    assert printed[pour_episode] == ["True", "4"]  # success, balls in the pot
    assert (tmp_path / "runs" / "sshape_field.pt").is_file()
    puck_episode = next(b for b in blocks if "CEPVelocity(gym.make" in b)
    assert printed[puck_episode] == ["0", "True"]  # no table contact, the mallet at the puck
    grasp_episodes = next(b for b in blocks if "dif_grasp_policy(env" in b)
    assert printed[grasp_episodes] == ["2"]  # grasps held of 5
