"""`mg eval cage`: reaching through clutter (thesis Tables 4.2 and 4.3) for our scenes.

Every method meets the same start states (episode i of every condition has seed + i); an
episode ends at the first success, at a collision or after 30 s. Rows are counts:
`{"method", "scene", "goal", "episodes", "success", "collide", "mean_time_to_goal_s"}`;
a bar chart of successes per scene and method is written next to the JSON.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mg_envs.task import task_of
from training.runner import EpisodeJob, episode_seeds, run_episodes, summarise

ENV_ID = "mg/CageReach-v0"
POLICIES = task_of(ENV_ID).policies


def cage_jobs(
    methods: list[str], scenes: list[str], goal: str, episodes: int, seed: int, cep_options: dict[str, Any]
) -> list[EpisodeJob]:
    return [
        EpisodeJob(
            env_id=ENV_ID,
            env_kwargs={"scene": scene, "goal": goal},
            policy=POLICIES[method],
            policy_kwargs=cep_options if method == "cep" else {},
            seed=episode_seed,
            tags={"method": method, "scene": Path(scene).stem, "goal": goal},
        )
        for method in methods
        for scene in scenes
        for episode_seed in episode_seeds(seed, episodes)
    ]


def evaluate_cage(
    methods: list[str], scenes: list[str], goal: str, episodes: int, seed: int, cep_options: dict[str, Any], **runner
) -> tuple[list[dict], list[dict]]:
    """(summary rows, per-episode rows)."""
    episode_rows = run_episodes(
        cage_jobs(methods, scenes, goal, episodes, seed, cep_options), desc="eval cage", **runner
    )
    return summarise(episode_rows), episode_rows


def plot_successes(rows: list[dict], path: Path) -> None:
    """Grouped bars: successes per scene, one bar per method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = list(dict.fromkeys(row["scene"] for row in rows))
    methods = list(dict.fromkeys(row["method"] for row in rows))
    width = 0.8 / len(methods)
    figure, axes = plt.subplots(figsize=(1.6 * len(scenes) + 2, 3.2))
    for index, method in enumerate(methods):
        counts = {row["scene"]: row for row in rows if row["method"] == method}
        heights = [counts[s]["success"] / counts[s]["episodes"] * 100 if s in counts else 0 for s in scenes]
        axes.bar([i + index * width for i in range(len(scenes))], heights, width, label=method.upper())
    axes.set_xticks([i + width * (len(methods) - 1) / 2 for i in range(len(scenes))], scenes)
    axes.set_ylabel("success (%)")
    axes.set_ylim(0, 100)
    axes.set_title(f"Reaching through clutter ({rows[0]['goal']} goal)")
    axes.legend(frameon=False)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
