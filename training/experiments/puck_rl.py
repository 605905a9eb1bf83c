"""`mg eval puck-rl`: RL through structured policies on `mg/PuckHit-v0` (thesis Sec. 4.5.3,
Fig. 4.13): CEP conditioned by ψ (Eq. 4.38) against direct (Eq. 4.36) and residual (Eq. 4.37)
operational-space control, under the rewards r1, r2 and r3, with PPO and SAC (or TD3, DDPG,
torchrl's PPO), over several seeds.

Every (policy, reward, algorithm, seed) is one `mg train` run (`training.train.agent`, the
thesis's hyperparameters, 3000-agent-step epochs = 10 episodes) in `OUT/<policy>-<reward>-
<algo>-s<seed>`; a run already there is reused, and continued (`--resume`) when it did fewer
timesteps than asked, so a longer budget extends an earlier evaluation. After training, the
agent runs `eval_episodes` deterministic episodes (seeds 10000 + i, the same for every run).
Rows: `{"policy", "reward", "algo", "seed", "timesteps", "collisions_total", "final_success",
"final_return", "wall_s"}`: the robot-table collisions (episodes with a contact) over the whole
training run, the deterministic episodes' success rate and mean return, and the training's wall
time. Figure (`puck_rl.png`, Fig. 4.13): per reward, the discounted return and the accumulated
collisions per epoch for each policy (the first algorithm; mean over seeds, min-max shaded), and
CEP's discounted return under each algorithm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from training.train.agent import train_or_continue
from training.train.epoch_log import read_progress
from training.train.run_config import RunConfig

ENV_ID = "mg/PuckHit-v0"
POLICIES = {"direct": "direct-osc", "residual": "residual-osc", "cep": "cep"}
REWARDS = ("r1", "r2", "r3")
EVAL_SEED = 10000
EPOCH_STEPS = 3000


@dataclass(frozen=True)
class PuckRun:
    policy: str
    reward: str
    algo: str
    seed: int
    timesteps: int
    out: str
    eval_episodes: int

    @property
    def name(self) -> str:
        return f"{self.policy}-{self.reward}-{self.algo}-s{self.seed}"


def run_folder(out: Path, policy: str, reward: str, algo: str, seed: int) -> Path:
    return Path(out) / f"{policy}-{reward}-{algo}-s{seed}"


def train_and_evaluate(run: PuckRun) -> dict[str, Any]:
    """One run (module docstring): trained, reused or continued, then evaluated."""
    from training.experiments.policy import eval_policy

    folder = Path(run.out)
    config = RunConfig(
        env_id=ENV_ID,
        algo=run.algo,
        wrapper=POLICIES[run.policy],
        env_kwargs={"reward": run.reward},
        timesteps=run.timesteps,
        seed=run.seed,
        epoch_steps=EPOCH_STEPS,
    )
    last = train_or_continue(config, folder)
    _, episodes = eval_policy(folder, run.eval_episodes, EVAL_SEED, progress=False)
    return {
        "policy": run.policy,
        "reward": run.reward,
        "algo": run.algo,
        "seed": run.seed,
        "timesteps": int(last["timesteps"]),
        "collisions_total": int(last["collisions_total"]),
        "final_success": float(np.mean([row["success"] for row in episodes])),
        "final_return": float(np.mean([row["return"] for row in episodes])),
        "wall_s": float(last["wall_s"]),
    }


def puck_rl_runs(
    policies: list[str], rewards: list[str], algos: list[str], seeds: int, timesteps: int, seed: int, out: Path,
    eval_episodes: int,
) -> list[PuckRun]:  # fmt: skip
    return [
        PuckRun(
            policy,
            reward,
            algo,
            seed + k,
            timesteps,
            str(run_folder(out, policy, reward, algo, seed + k)),
            eval_episodes,
        )  # fmt: skip
        for reward in rewards
        for algo in algos
        for policy in policies
        for k in range(seeds)
    ]


def _curves(runs: list[PuckRun], key: str, **match) -> np.ndarray:
    """(epochs, runs) arrays of `key` per matching run group, truncated to the shortest."""
    series = [
        [row[key] for row in read_progress(Path(run.out) / "progress.csv")]
        for run in runs
        if all(getattr(run, k) == v for k, v in match.items())
    ]
    if not series:
        return np.zeros((0, 0))
    length = min(len(values) for values in series)
    return np.array([values[:length] for values in series]).T


def plot_puck_rl(runs: list[PuckRun], path: Path) -> None:
    """Fig. 4.13: rows = rewards; columns = discounted return and accumulated collisions per
    policy (the first algorithm), then CEP's discounted return per algorithm."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rewards = list(dict.fromkeys(run.reward for run in runs))
    algos = list(dict.fromkeys(run.algo for run in runs))
    policies = list(dict.fromkeys(run.policy for run in runs))
    figure, axes = plt.subplots(len(rewards), 3, figsize=(13, 3.2 * len(rewards)), squeeze=False)
    colours = {"direct": "tab:red", "residual": "tab:orange", "cep": "tab:blue"}

    def band(axis, values: np.ndarray, label: str, colour=None) -> None:
        if len(values) == 0:
            return
        epochs = np.arange(1, len(values) + 1)
        line = axis.plot(epochs, values.mean(1), label=label, color=colour)[0]
        axis.fill_between(epochs, values.min(1), values.max(1), color=line.get_color(), alpha=0.2)

    for row, reward in enumerate(rewards):
        for policy in policies:
            match = {"reward": reward, "algo": algos[0], "policy": policy}
            band(axes[row, 0], _curves(runs, "discounted_return_mean", **match), policy, colours.get(policy))
            band(axes[row, 1], _curves(runs, "collisions_total", **match), policy, colours.get(policy))
        for algo in algos:
            band(axes[row, 2], _curves(runs, "discounted_return_mean", reward=reward, algo=algo,
                                       policy="cep"), algo)  # fmt: skip
        axes[row, 0].set_ylabel(f"{reward}\ndiscounted return")
        axes[row, 1].set_ylabel("accumulated collisions")
        axes[row, 2].set_ylabel("CEP: discounted return")
        for axis in axes[row]:
            axis.legend(fontsize=8)
            axis.grid(alpha=0.3)
    for axis in axes[-1]:
        axis.set_xlabel(f"epoch ({EPOCH_STEPS} agent steps)")
    axes[0, 0].set_title(f"return ({algos[0]})")
    axes[0, 1].set_title(f"robot-table collisions ({algos[0]})")
    axes[0, 2].set_title("CEP under each algorithm")
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
