"""`CEPVelocity`: the agent's action is the tip's desired velocity ψ, one energy of a CEP that
also pulls the mallet to the puck and keeps the arm off the table (thesis Eq. 4.38, the
structured policy of the puck-hitting study).

The agent outputs ψ, a normalised Box in [-1, 1]^3 scaled by `max_speed` (m/s). For each agent
step the wrapper runs, for `inner_steps` env steps (`mg_policies.common.macro_step`), the CEP of
`mg_policies.cep.puck.PuckCEPController`: ψ conditions its velocity-tracking energy, and the
puck attractor, the table's hard energy and the joint limits stay as fixed priors; the product
is maximised by sampling at every env step. Whatever the agent asks, the arm moves only where
the table energy allows. With ψ = 0 the attractor alone brings the mallet to the puck.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from mg_envs.core.validation import integer, positive_number
from mg_policies.cep.puck import PuckCEPController, PuckEnergies, joint_accelerations
from mg_policies.common.macro_step import MacroStepWrapper
from mg_policies.common.sampling import OptimiserConfig


def require_puck_env(env: gym.Env, wrapper: str) -> None:
    """A TypeError unless `env` is an acceleration-controlled `mg/PuckHit-v0`."""
    inner = env.unwrapped
    if not hasattr(inner, "puck_position") or getattr(inner, "control", None) != "acceleration":
        raise TypeError(f"{wrapper} drives mg/PuckHit-v0 (the puck and the table), got {type(inner).__name__}")


class CEPVelocity(MacroStepWrapper):
    """The desired tip velocity ψ as the action of a `mg/PuckHit-v0` env, executed by CEP.

    Args:
        env: a PuckHit env (wrapped or not).
        inner_steps: env steps (CEP control steps) per agent step.
        max_speed: m/s of desired tip velocity for a unit action component.
        particles, steps, method: CEP's optimiser (see `OptimiserConfig`).
        energies: `PuckEnergies` fields to override, e.g. {"attractor_alpha": 0.1}.
        seed: seed of CEP's sampler at the first reset; `reset(seed=s)` reseeds it with s.
    """

    def __init__(
        self,
        env: gym.Env,
        inner_steps: int = 10,
        max_speed: float = 1.0,
        particles: int = 50,
        steps: int = 1,
        method: str = "cem",
        energies: dict | None = None,
        seed: int = 0,
    ):
        spec = dict(max_speed=max_speed, particles=particles, steps=steps, method=method, energies=energies, seed=seed)
        super().__init__(env, gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32), inner_steps, spec)
        require_puck_env(env, "CEPVelocity")
        self.max_speed = positive_number("max_speed", max_speed)
        integer("seed", seed)
        inner = env.unwrapped
        self.controller = PuckCEPController(
            inner.robot,
            inner.tip_offset,
            inner.max_joint_acceleration,
            inner.control_dt,
            energies=PuckEnergies(**(energies or {})),
            optimiser=OptimiserConfig(particles=particles, steps=steps, method=method),
            seed=seed,
        )
        self.psi = np.zeros(3)

    def on_reset(self, seed: int | None) -> None:
        self.psi = np.zeros(3)
        if seed is not None:
            self.controller.generator.manual_seed(seed)

    def condition(self, action: np.ndarray) -> None:
        self.psi = np.asarray(action, dtype=float) * self.max_speed

    def inner_action(self, obs) -> np.ndarray:
        inner = self.env.unwrapped
        puck = obs["observation"][3:6]
        acceleration = self.controller.joint_acceleration(inner.q, inner.qdot, puck, self.psi)
        return np.clip(acceleration / inner.max_joint_acceleration, -1.0, 1.0).astype(np.float32)

    @classmethod
    def inner_actions(cls, wrappers: list[CEPVelocity], observations: list) -> list[np.ndarray]:
        """Every wrapper's `inner_action` from one compiled CEP call (`puck.joint_accelerations`)."""
        inners = [wrapper.env.unwrapped for wrapper in wrappers]
        accelerations = joint_accelerations(
            [wrapper.controller for wrapper in wrappers],
            np.array([inner.q for inner in inners]),
            np.array([inner.qdot for inner in inners]),
            np.array([obs["observation"][3:6] for obs in observations]),
            np.array([wrapper.psi for wrapper in wrappers]),
        )
        return [
            np.clip(acceleration / inner.max_joint_acceleration, -1.0, 1.0).astype(np.float32)
            for acceleration, inner in zip(accelerations, inners)
        ]
