"""`CEPAction`: the agent's action conditions CEP (thesis Sec. 4.4, Eqs. 4.31-4.34).

The agent outputs psi, a normalised Box in [-1, 1]^4 with named slices: `target_offset`
(3, scaled to +-`offset_range` metres around the scene's target) and `metric_scale` (1, a
log-scale factor on the target leaf's metric, exp(psi * ln(max_metric_scale))). With
`offset_fade` = r the offset shrinks as the flange nears the target, by min(1, d / r) with d the
flange's distance to the target at the agent step's start: far away the agent steers CEP's
target (a via point), near it CEP converges on the true target whatever the agent asks (without
it, any offset the agent leaves near the target is an offset of where the arm ends). For each agent
step the wrapper runs CEP for `inner_steps` env steps with those parameters
(`mg_policies.common.macro_step`); the obstacle, joint-limit and joint-velocity energies stay as
fixed priors, so whatever the agent asks, the arm only moves where CEP's hard energies allow.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np

from mg_envs.core.validation import finite_number, integer, positive_number
from mg_policies.arm.reach import ReachPolicy, reach_problem
from mg_policies.cep.reach import CEPReachController, joint_accelerations
from mg_policies.common.macro_step import MacroStepWrapper
from mg_policies.common.sampling import OptimiserConfig

ACTION_SLICES = {"target_offset": slice(0, 3), "metric_scale": slice(3, 4)}


class CEPAction(MacroStepWrapper):
    """CEP parameters as the action of a `mg/CageReach-v0` env.

    Args:
        env: a CageReach env (wrapped or not).
        inner_steps: env steps (CEP control steps) per agent step.
        offset_range: metres of target offset for a unit action.
        max_metric_scale: the target metric is scaled within [1 / max, max].
        offset_fade: metres; None (the offset as asked) or the distance to the target within
            which the offset shrinks in proportion (module docstring).
        particles, steps, method: CEP's optimiser (see `OptimiserConfig`).
        seed: seed of CEP's sampler at the first reset; `reset(seed=s)` reseeds it with s, and
            a reset without a seed continues its stream (each episode draws new CEP noise).
    """

    def __init__(
        self,
        env: gym.Env,
        inner_steps: int = 10,
        offset_range: float = 0.1,
        max_metric_scale: float = 10.0,
        offset_fade: float | None = None,
        particles: int = 50,
        steps: int = 1,
        method: str = "cem",
        seed: int = 0,
    ):
        spec = dict(
            offset_range=offset_range,
            max_metric_scale=max_metric_scale,
            offset_fade=offset_fade,
            particles=particles,
            steps=steps,
            method=method,
            seed=seed,
        )
        super().__init__(env, gym.spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32), inner_steps, spec)
        inner = env.unwrapped
        if not (hasattr(inner, "scene") and hasattr(inner, "robot") and hasattr(inner, "goal")):
            raise TypeError(f"CEPAction needs a CageReach env (scene, robot, goal); got {type(inner).__name__}")
        if not isinstance(env.action_space, gym.spaces.Box) or env.action_space.shape != (inner.robot.nv,):
            raise TypeError(f"CEPAction needs a Box action space of joint accelerations, got {env.action_space}")
        self.offset_range = positive_number("offset_range", offset_range)
        self.log_metric_range = math.log(finite_number("max_metric_scale", max_metric_scale, 1.0))
        self.offset_fade = None if offset_fade is None else positive_number("offset_fade", offset_fade)
        self.optimiser = OptimiserConfig(particles=particles, steps=steps, method=method)
        self.seed = integer("seed", seed)
        self.controller: CEPReachController | None = None

    def on_reset(self, seed: int | None) -> None:
        if self.controller is None:
            problem = reach_problem(self.env)
            self._target = np.array(problem.target_position, dtype=float)
            self.controller = CEPReachController(problem, optimiser=self.optimiser, seed=self.seed)
            self._policy = ReachPolicy(self.controller, problem.max_acceleration)
            self._base_energies = self.controller.energies
        if seed is not None:
            self.controller.generator.manual_seed(seed)

    def condition(self, action: np.ndarray) -> None:
        """Set CEP's target and target metric from the agent's action (Eq. 4.33)."""
        offset = action[ACTION_SLICES["target_offset"]] * self.offset_range
        if self.offset_fade is not None:
            distance = float(np.linalg.norm(self._obs["achieved_goal"][:3] - self._target))
            offset = offset * min(1.0, distance / self.offset_fade)
        scale = math.exp(float(action[ACTION_SLICES["metric_scale"]][0]) * self.log_metric_range)
        self.controller.target_position = self._target + offset
        self.controller.energies = dataclasses.replace(
            self._base_energies, target_metric=self._base_energies.target_metric * scale
        )

    def inner_action(self, obs) -> np.ndarray:
        return self._policy(obs)

    @classmethod
    def inner_actions(cls, wrappers: list[CEPAction], observations: list) -> list[np.ndarray]:
        """Every wrapper's `inner_action` from one compiled CEP call (`reach.joint_accelerations`),
        with `ReachPolicy`'s normalisation."""
        n = wrappers[0].controller.robot.nv
        states = np.array([obs["observation"][: 2 * n] for obs in observations])
        qs, qdots = np.ascontiguousarray(states[:, :n]), np.ascontiguousarray(states[:, n:])
        accelerations = joint_accelerations([wrapper.controller for wrapper in wrappers], qs, qdots)
        return [
            np.clip(acceleration / wrapper._policy.max_acceleration, -1.0, 1.0).astype(np.float32)
            for acceleration, wrapper in zip(accelerations, wrappers)
        ]
