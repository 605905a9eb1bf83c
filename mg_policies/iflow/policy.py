"""`FieldPolicy`: a stable vector field on S² as a controller of `mg/S2VectorField-v0`.

The field is any callable `velocity_fn(x, goal) -> v` on torch tensors (..., 3): x points on
S², goal the attractor, v a tangent velocity at x (rad/s), e.g. a learnt iFlow field's
`StableVectorField.velocity(x, goal)`.

`latent_field` is the exact stable field of the thesis with Φ = identity (Eq. 3.22): in the
tangent coordinates at the goal, u = Log_goal(x), the latent dynamics are u̇ = -u; pushed
forward through Exp_goal this is the velocity Log_x(goal) at x (`mg_envs.lie.s2.log(x, goal)`,
not -log(x, goal), which points away from the goal): along the geodesic to the goal, with speed
equal to the distance, so d(t) = d(0)·e^(-t) from every start but the antipode.

The policy turns v into the env's normalised action: v / max_speed, projected onto T_x S²;
where a component would leave [-1, 1] the whole vector is scaled down (the direction is kept,
the speed saturates at the env's max speed).
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch

from mg_envs.lie import s2
from mg_policies.iflow.charts import S2Chart

VelocityFn = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


def latent_field(x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
    """Log_x(goal): the latent field u̇ = -u at the goal's tangent space, seen at x (Φ = identity)."""
    return s2.log(x, goal)


class FieldPolicy:
    """`policy(obs) -> action` for an S²-point env from a vector field `velocity_fn(x, goal)`.

    Args:
        velocity_fn: maps x (..., 3) and goal (..., 3) to a tangent velocity (..., 3) (rad/s).
        env: the `mg/S2VectorField-v0` env (wrapped or not): gives `max_speed` and the action
            space.
        dtype: the torch dtype the field is evaluated in (float64 by default; float32 for a
            float32 network).
    """

    def __init__(self, velocity_fn: VelocityFn, env: gym.Env, dtype: torch.dtype = torch.float64):
        inner = env.unwrapped
        space = env.action_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (3,) or not hasattr(inner, "max_speed"):
            raise TypeError(f"FieldPolicy needs an S2VectorField env (max_speed, Box(3,) actions), got {inner}")
        self.velocity_fn = velocity_fn
        self.max_speed = float(inner.max_speed)
        self.low, self.high = space.low.astype(float), space.high.astype(float)
        self.action_dtype = space.dtype
        self.dtype = dtype

    def velocity(self, x: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The field's tangent velocity at x (float64 numpy, projected onto T_x S²)."""
        with torch.no_grad():
            xt = torch.as_tensor(np.asarray(x, dtype=float), dtype=self.dtype)
            gt = torch.as_tensor(np.asarray(goal, dtype=float), dtype=self.dtype)
            v = self.velocity_fn(xt, gt)
            x64, v64 = xt.to(torch.float64), torch.as_tensor(v).to(torch.float64)
            return s2.project_tangent(x64, v64).numpy()

    def action(self, x: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The normalised action for the velocity at x towards goal, inside the action Box."""
        a = self.velocity(x, goal) / self.max_speed
        over = np.maximum(np.max(np.where(a >= 0, a / self.high, a / self.low), axis=-1, keepdims=True), 1.0)
        return np.clip(a / over, self.low, self.high).astype(self.action_dtype)

    def __call__(self, obs: dict[str, np.ndarray], goal: np.ndarray | None = None) -> np.ndarray:
        """The action for a Dict observation, towards `goal` (default its `desired_goal`)."""
        return self.action(obs["observation"], obs["desired_goal"] if goal is None else goal)


def field_policy(env: gym.Env, seed: int, checkpoint: str | None = None) -> FieldPolicy:
    """A stable field as a policy of an S2VectorField env (the runner's factory signature,
    `training.runner`): the field fitted in `checkpoint` (a `save_checkpoint` file), in its
    own dtype, or without one the exact field `latent_field`. Deterministic: `seed` is unused."""
    if checkpoint is None:
        return FieldPolicy(latent_field, env)
    from mg_policies.iflow.training import load_checkpoint

    field, _ = load_checkpoint(checkpoint)
    if not isinstance(getattr(field, "chart", None), S2Chart):
        found = type(getattr(field, "chart", None)).__name__
        raise ValueError(f"{checkpoint} holds a field on a {found}; the S² env needs one on S2Chart")
    return FieldPolicy(field.velocity, env, dtype=next(field.parameters()).dtype)
