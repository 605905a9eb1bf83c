"""The documentation site (`mkdocs.yml`, `docs/`): every registered env, declared wrapper and
experiment has its page in the nav; each page's Python examples run as written and print what
they say; every `mg ...` command line in them parses with the real parser; and
`mkdocs build --strict` builds the site without a warning.

Fences: ```python blocks are examples, run in order in one namespace per page (a reader pasting
them into one session) from an empty folder, with `MG_CACHE_DIR` there too; ```py blocks are
file contents (`title="path"`), compiled but not run; ```bash / ```sh / ```console lines that
start with `mg ` are parsed, not run (they validate flags and values without the experiments).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from mg_envs.task import Task, declared_tasks
from mg_policies.wrappers import WRAPPER_NAMES
from training.cli.main import build_parser
from training.registry import mg_env_ids

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^```([^\n]*)\n(.*?)^```[ \t]*$", re.S | re.M)
SHELLS = ("bash", "sh", "console")
ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=\S*$")

# pages whose examples take minutes (demonstrations generated, then a full fit) or several seconds
# (a fit, a pick, a puck episode): `pytest -m slow`
SLOW_PAGES = {
    "envs/se2_peg.md", "envs/se3_pour.md", "guides/demonstrations.md", "guides/training.md", "policies/pick.md",
    "policies/iflow.md", "policies/grasp.md", "envs/puck_hit.md", "guides/adding-an-experiment.md",
}  # fmt: skip

# page -> {text that picks the block: what it prints, as words}; a trailing "..." matches a prefix
PRINTS = {
    "quickstart.md": {"cep_policy(env": "True False", "CEPAction(gym.make": "Box(-1.0, 1.0, (4,), float32)"},
    "envs/cage_reach.md": {"cep_policy(env": "True False (23,)"},
    "envs/s2_field.md": {"field_policy(env": "(3, 250, 3) 0.01 True"},
    "envs/se2_peg.md": {"ArmFieldPolicy(field, env)": "True False"},
    "envs/se3_pour.md": {'gym.make("mg/SE3Pour-v0"': "True 4"},
    "envs/grasp_mug.md": {"action_space.sample()": "(11,) True 0.0"},
    "envs/pick_clutter.md": {"waypoints_to_action": "(84,) True False"},
    "envs/puck_hit.md": {"puck_strike_policy(env": "(18,) ..."},
    "wrappers/index.md": {
        "structured_wrapper(": "('none', 'cep', 'direct-osc', 'residual-osc', 'iflow-goal', 'grasp-cost') CEPVelocity "
        "CEPVelocity Box(-1.0, 1.0, (3,), float32)"
    },
    "wrappers/cep_action.md": {"CEPAction(gym.make": "Box(-1.0, 1.0, (4,), float32) False True"},
    "wrappers/cep_velocity.md": {"CEPVelocity(gym.make": "0"},
    "wrappers/direct_osc.md": {"DirectOSC(gym.make": "True"},
    "wrappers/residual_osc.md": {"ResidualOSC(gym.make": "True"},
    "wrappers/iflow_goal.md": {"IFlowGoal(gym.make": "Box(-1.0, 1.0, (2,), float32) 0.5"},
    "wrappers/grasp_cost.md": {"GraspCost(gym.make": "Box(-1.0, 1.0, (6,), float32) True ..."},
    "policies/cep.md": {"cep_policy(env": "True False"},
    "policies/baselines.md": {"rmp_policy": "rmp_policy False apf_policy False"},
    "policies/iflow.md": {"FieldPolicy(": "True True"},
    "policies/grasp.md": {"dif_grasp_policy(env": "2", "sample_grasps(model": "torch.Size([20, 4, 4]) torch.float64"},
    "policies/pick.md": {"joint_dif_policy(env": "True 0"},
    "guides/training.md": {"GymEnv(": "torch.Size([100, 23])"},
    "guides/demonstrations.md": {"field_policy(env": "True True"},
    "guides/adding-a-task.md": {"task.check()": "7500 ['apf', 'cep', 'rmp'] cage_1 7 task ..."},
    "guides/adding-a-wrapper.md": {"class JointTarget": "Box(-1.0, 1.0, (7,), float32) True"},
}


def fences(page: str) -> list[tuple[str, str]]:
    """(info string, body) of every fenced block of `docs/<page>`."""
    return [(info.strip(), body) for info, body in FENCE.findall((DOCS / page).read_text())]


def language(info: str) -> str:
    return info.split()[0] if info else ""


def doc_pages() -> list[str]:
    return sorted(str(path.relative_to(DOCS)) for path in DOCS.rglob("*.md"))


def nav_pages() -> list[str]:
    def walk(entry):
        if isinstance(entry, str):
            yield entry
        elif isinstance(entry, dict):
            for value in entry.values():
                yield from walk(value)
        elif isinstance(entry, list):
            for item in entry:
                yield from walk(item)

    return list(walk(yaml.safe_load((ROOT / "mkdocs.yml").read_text())["nav"]))


def command_lines(text_blocks: list[str]) -> list[str]:
    """The `mg ...` lines of shell blocks: continuation lines joined, a console's `$ ` prompt and
    leading `NAME=value` assignments dropped."""
    lines = []
    for block in text_blocks:
        for line in block.replace("\\\n", " ").splitlines():
            words = line.strip().removeprefix("$ ").split(" ")
            while words and ASSIGNMENT.match(words[0]):
                words = words[1:]
            line = " ".join(words)
            if line.startswith("mg "):
                lines.append(line)
    return lines


def task_page(task: Task) -> str:
    """`envs/<task folder>.md`: the folder of `mg_envs/<task>/` that holds the env."""
    return f"envs/{task.entry_point.split(':')[0].split('.')[1]}.md"


PAGES = doc_pages()
TASKS = declared_tasks()
EXAMPLE_PAGES = [page for page in PAGES if any(language(info) == "python" for info, _ in fences(page))]


# --- (a) every env, wrapper and experiment has its page, every page is in the nav -------------
def test_every_page_is_in_the_nav_and_every_nav_entry_is_a_page():
    nav = nav_pages()
    assert sorted(nav) == PAGES
    assert len(nav) == len(set(nav))


@pytest.mark.parametrize("env_id", mg_env_ids())
def test_every_registered_id_has_a_page_that_shows_its_declaration(env_id):
    task = TASKS[env_id]
    page = task_page(task)
    assert page in PAGES, f"{env_id} needs the page docs/{page}"
    text = (DOCS / page).read_text()
    assert f"# {env_id}\n" in text
    assert f"`{task.entry_point}`" in text
    assert f"::: {task.entry_point.replace(':', '.')}" in text  # the class docstring, rendered
    assert f"| max_episode_steps | {task.max_episode_steps} " in text
    declaration = text[text.index("## Declaration") :].split("\n## ")[0]
    for name in [*task.policies, *task.wrappers, *task.experiments]:
        assert f"`{name}`" in declaration, f"docs/{page}: the declaration table lacks {name!r}"
    for experiment in task.experiments:
        assert f"../results/{experiment}.md" in declaration
    pictures = re.findall(r"!\[[^\]]*\]\(([^)]+\.png)\)", text)
    assert pictures and all((DOCS / page).parent.joinpath(p).resolve().is_file() for p in pictures)


@pytest.mark.parametrize("name", [name for name in WRAPPER_NAMES if name != "none"])
def test_every_wrapper_name_has_a_page_per_class_it_means(name):
    classes = {task.wrappers[name] for task in TASKS.values() if name in task.wrappers}
    assert classes
    for path in classes:
        module, _, cls = path.partition(":")
        page = f"wrappers/{module.rsplit('.', 1)[1]}.md"
        assert page in PAGES, f"the wrapper {cls} ({name!r}) needs the page docs/{page}"
        text = (DOCS / page).read_text()
        assert f"# {cls}\n" in text and f"`{name}`" in text and f"::: {module}.{cls}" in text


def test_every_declared_experiment_has_a_results_page():
    experiments = {name for task in TASKS.values() for name in task.experiments}
    missing = sorted(name for name in experiments if f"results/{name}.md" not in PAGES)
    assert not missing, f"results pages missing for {missing}"


def test_results_pages_give_a_command_a_revision_and_a_host_for_their_tables():
    experiments = {name for task in TASKS.values() for name in task.experiments}
    tables = [f"results/{name}.md" for name in experiments] + [p for p in PAGES if p.startswith("results/bench-")]
    for page in tables:
        text = (DOCS / page).read_text()
        assert text.count("| command | ") >= 1 and text.count("| command | ") == text.count("| revision | "), page
        assert text.count("| host | ") == text.count("| command | "), page
        assert command_lines([body for info, body in fences(page) if language(info) in SHELLS]), page


# --- (b) the examples run, the command lines parse ---------------------------------------------
def run_blocks(blocks: list[str], filename: str) -> list[list[str]]:
    """Run the blocks in order in one namespace; the words each printed."""
    namespace: dict = {"__name__": "docs_example"}
    printed = []
    for block in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(block, filename, "exec"), namespace)
        printed.append(out.getvalue().split())
    return printed


def matches(words: list[str], expected: str) -> bool:
    wanted = expected.split()
    if wanted and wanted[-1] == "...":
        return words[: len(wanted) - 1] == wanted[:-1]
    return words == wanted


@pytest.mark.parametrize(
    "page", [pytest.param(page, marks=pytest.mark.slow) if page in SLOW_PAGES else page for page in EXAMPLE_PAGES]
)
def test_the_python_examples_of_a_page_run_and_print_what_it_says(page, tmp_path, monkeypatch, one_torch_thread):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MG_CACHE_DIR", str(tmp_path / "cache"))
    blocks = [body for info, body in fences(page) if language(info) == "python"]
    printed = run_blocks(blocks, str(DOCS / page))
    for picks, expected in PRINTS.get(page, {}).items():
        chosen = [words for block, words in zip(blocks, printed) if picks in block]
        assert len(chosen) == 1, f"docs/{page}: {len(chosen)} python blocks contain {picks!r}"
        assert matches(chosen[0], expected), f"docs/{page}: the block with {picks!r} printed {chosen[0]}"


def test_every_printed_expectation_names_a_page_with_examples():
    assert set(PRINTS) <= set(EXAMPLE_PAGES)


@pytest.mark.parametrize("page", PAGES)
def test_file_blocks_compile(page):
    for info, body in fences(page):
        if language(info) == "py":
            compile(body, f"docs/{page}: {info}", "exec")


@pytest.mark.parametrize("page", [page for page in PAGES if any(language(i) in SHELLS for i, _ in fences(page))])
def test_the_mg_command_lines_of_a_page_parse(page):
    lines = command_lines([body for info, body in fences(page) if language(info) in SHELLS])
    for line in lines:
        arguments = shlex.split(line, comments=True)[1:]
        try:
            build_parser().parse_args(arguments)
        except SystemExit as error:
            pytest.fail(f"docs/{page}: `{line}` does not parse (exit {error.code})")


def test_the_docs_hold_the_commands_of_every_experiment():
    lines = command_lines([body for page in PAGES for info, body in fences(page) if language(info) in SHELLS])
    commands = {" ".join(shlex.split(line, comments=True)[1:3]) for line in lines}
    experiments = {name for task in TASKS.values() for name in task.experiments}
    assert {f"eval {name}" for name in experiments} <= commands
    tools = {"bench cep", "bench env", "bench iflow", "bench grasp-sampling", "train iflow", "train grasp-dif"}
    tools.add("eval demos")
    assert tools <= commands


# --- (c) the site builds ----------------------------------------------------------------------
def test_mkdocs_builds_the_site_strictly_without_a_warning(tmp_path):
    mkdocs = Path(sys.executable).with_name("mkdocs")
    result = subprocess.run(
        [str(mkdocs), "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"), "--site-dir", str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "WARNING" not in result.stdout + result.stderr
    for page in PAGES:
        built = tmp_path / (page.removesuffix(".md").removesuffix("index") + "/index.html").lstrip("/")
        assert built.is_file(), built
