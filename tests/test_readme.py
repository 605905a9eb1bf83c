"""The README's Python examples run as written and print what the README says they print; the
README stays a front page (the set-up commands, links into the docs that exist)."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(), re.S)


def test_readme_examples_run_in_order_and_reach_their_goals(tmp_path, monkeypatch, one_torch_thread):
    """One namespace for all blocks, as a reader pasting them into one session; the CEP
    episode reaches the target without collision, the S² field policy reaches the goal, and
    CEPVelocity with ψ = 0 brings the mallet to the puck without touching the table."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))
    blocks = python_blocks()
    assert len(blocks) == 3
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
    assert (tmp_path / "runs" / "sshape_field.pt").is_file()
    puck_episode = next(b for b in blocks if "CEPVelocity(gym.make" in b)
    assert printed[puck_episode] == ["0", "True"]  # no table contact, the mallet at the puck


def test_readme_is_a_front_page_whose_links_exist():
    text = README.read_text()
    assert len(text.splitlines()) <= 150
    assert "make test" in text and "make demo" in text
    links = re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text)
    assert any(link.startswith("docs/results/") for link in links)
    missing = [link for link in links if "://" not in link and not (README.parent / link).exists()]
    assert not missing, f"README links to missing files: {missing}"


def test_readme_results_table_has_the_rows_of_the_results_index():
    """The headlines are written twice (the front page and docs/results/index.md): the same rows,
    with the links rebased, so that one is not updated without the other."""
    index = (README.parent / "docs" / "results" / "index.md").read_text()

    def rows(text: str, prefix: str) -> list[str]:
        lines = [line for line in text.splitlines() if line.startswith("| `mg ")]
        return [re.sub(r"\]\(" + re.escape(prefix), "](", line) for line in lines]

    assert rows(README.read_text(), "docs/results/") == rows(index, "")
