"""`IFlowGoal`: the agent's action moves the attractor of a stable vector field.

On S² (`mg/S2VectorField-v0`) the agent outputs a normalised Box in [-1, 1]^2: a goal offset
u = action · `max_offset` (rad) in the tangent coordinates of the env's goal g (frame
`mg_envs.lie.s2.tangent_basis`), and the offset goal is g' = Exp_g(E(g)·u) (`s2.exp_coords`);
the field runs as the controller through `FieldPolicy`.

On an arm task whose field lives on the end effector's pose (`mg/SE2Peg-v0`, `mg/SE3Pour-v0`;
the thesis's LogMap origin, Sec. 3.4.3) the action is a tangent vector at the goal pose, Box [-1, 1]^d with
d the group's dimension (3 for SE(2), 6 for SE(3)): translation parts times `max_offset`
(metres), rotation parts times `max_angle` (rad), u, and the offset goal is g' = g·Exp(u), the
offset expressed in the goal's frame (`mg_envs.lie.se2` / `se3`). The goal g is the field's,
the env's `nominal_goal_pose` where it has one (the peg's demonstrations' goal, which a moved
wall leaves: the agent then finds the hole), else its `goal_pose`. The field runs through
`ArmFieldPolicy` and the operational-space controller. This needs the field's checkpoint
(`mg eval peg` writes them).

For each agent step the wrapper recentres the field at g' and runs it for `inner_steps` env
steps (`mg_policies.common.macro_step`). The field stays stable whatever the agent asks: it
converges to g', which is within the offset bounds of g. The action 0 gives g' = g exactly, so
it reproduces the plain field policy (on a moved peg wall the plain policy follows the env's
goal, the zero action the demonstrations'). Rewards stay the env's (towards its own goal).
"""

from __future__ import annotations

import os

import gymnasium as gym
import numpy as np
import torch

from mg_envs.lie import s2, se2, se3
from mg_policies.common.macro_step import MacroStepWrapper
from mg_policies.iflow.arm_policy import arm_field_policy
from mg_policies.iflow.policy import field_policy

OBS_KEYS = ("observation", "achieved_goal", "desired_goal")
POSE_GROUPS = {(3, 3): (se2, 2), (4, 4): (se3, 3)}  # group and translation dimension by pose shape
GROUPS_BY_NAME = {group.__name__: group for group, _ in POSE_GROUPS.values()}


def _check_sphere_spaces(env: gym.Env) -> None:
    obs, act = env.observation_space, env.action_space
    if not isinstance(obs, gym.spaces.Dict) or any(
        not isinstance(obs.spaces.get(k), gym.spaces.Box) or obs.spaces[k].shape != (3,) for k in OBS_KEYS
    ):
        raise TypeError(f"IFlowGoal needs a Dict observation of 3-vectors {OBS_KEYS} (a point on S²), got {obs}")
    if not isinstance(act, gym.spaces.Box) or act.shape != (3,):
        raise TypeError(f"IFlowGoal needs a Box(3,) action space of tangent velocities, got {act}")
    if not hasattr(env.unwrapped, "max_speed"):
        raise TypeError(
            "IFlowGoal needs an S2VectorField env (with max_speed) or an arm env with tip_pose, "
            f"got {type(env.unwrapped).__name__}"
        )


class IFlowGoal(MacroStepWrapper):
    """An iFlow goal offset as the action of a `mg/S2VectorField-v0` or an arm env (module docstring).

    Args:
        env: an S2VectorField env, or an arm env with `tip_pose()` (`mg/SE2Peg-v0`), wrapped or not.
        checkpoint: the stable field, a `mg_policies.iflow.save_checkpoint` file (evaluated in
            the dtype it was saved in); on S² None gives the exact latent field (Φ = identity,
            `mg_policies.iflow.policy.latent_field`), an arm env needs one.
        inner_steps: env steps per agent step.
        max_offset: goal offset for a unit action component: rad on S², metres of translation
            on an arm.
        max_angle: rad of rotation offset for a unit action component (arm envs).
    """

    def __init__(
        self,
        env: gym.Env,
        checkpoint: str | None = None,
        inner_steps: int = 10,
        max_offset: float = 0.5,
        max_angle: float = 0.5,
    ):
        if checkpoint is not None and not isinstance(checkpoint, (str, os.PathLike)):
            raise TypeError(
                f"checkpoint must be the path of a save_checkpoint file or None, got {type(checkpoint).__name__} "
                "(the wrapper's arguments are JSON data, so that env.spec rebuilds it)"
            )
        checkpoint = None if checkpoint is None else str(checkpoint)
        self.on_arm = hasattr(env.unwrapped, "tip_pose")
        if not (0 < max_offset < np.pi and 0 < max_angle < np.pi):
            raise ValueError(f"need 0 < max_offset < pi and 0 < max_angle < pi, got {max_offset}, {max_angle}")
        if self.on_arm:
            self.policy = arm_field_policy(env, 0, checkpoint)
            if self.policy.space != "task":
                raise ValueError(
                    "IFlowGoal moves a goal pose: it needs a field on the end effector's pose (space 'task'), "
                    f"not {self.policy.space!r}"
                )
            group, translation_dim = POSE_GROUPS[tuple(env.unwrapped.goal_pose.shape)]
            self.group_name = group.__name__  # a name, not the module: the wrapper pickles
            dim = self.policy.field.chart.dim
            self.scale = np.r_[[max_offset] * translation_dim, [max_angle] * (dim - translation_dim)]
        else:
            _check_sphere_spaces(env)
            self.policy = field_policy(env, 0, checkpoint)
            dim, self.scale = 2, np.full(2, float(max_offset))
        action_space = gym.spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
        spec = {"checkpoint": checkpoint, "max_offset": max_offset, "max_angle": max_angle}
        super().__init__(env, action_space, inner_steps, spec)
        self.max_offset, self.max_angle = float(max_offset), float(max_angle)
        self.offset_goal: np.ndarray | None = None

    def on_reset(self, seed: int | None) -> None:
        self.offset_goal = None

    def goal_for(self, action: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The offset goal of a normalised action (clipped to [-1, 1]) at the goal g: on S²
        Exp_g(E(g)·u), on an arm's pose g·Exp(u), u the action times the offset bounds."""
        u = torch.from_numpy(np.clip(np.asarray(action, dtype=float), -1.0, 1.0) * self.scale)
        goal = torch.from_numpy(np.asarray(goal, dtype=float))
        if self.on_arm:
            return (goal @ GROUPS_BY_NAME[self.group_name].exp(u)).numpy()
        offset = s2.exp_coords(goal, u).numpy()
        return offset / np.linalg.norm(offset)

    def condition(self, action: np.ndarray) -> None:
        goal = self._obs["desired_goal"]
        if self.on_arm:
            inner = self.env.unwrapped
            goal = getattr(inner, "nominal_goal_pose", inner.goal_pose)
        self.offset_goal = self.goal_for(action, goal)

    def inner_action(self, obs) -> np.ndarray:
        return self.policy(obs, self.offset_goal)

    def step_info(self, info: dict) -> dict:
        return {**info, "offset_goal": self.offset_goal.copy()}
