"""`DirectOSC`: the agent's action is the end effector's desired velocity, tracked by
operational-space control (thesis Eq. 4.36, the direct baseline of the puck-hitting study).

The agent outputs ψ, a normalised Box in [-1, 1]^3 scaled by `max_speed` (m/s): the desired
linear velocity of the env's tip (its `tip_offset` from the flange, e.g. `mg/PuckHit-v0`'s
mallet tip; the flange where an env has none). For each agent step the wrapper runs, for
`inner_steps` env steps (`mg_policies.common.macro_step`), the joint accelerations

    a = k_v (J⁺ ψ + (I − J⁺J) k (q_rest − q) − q̇),

the resolved-rate form of J⁺K(ψ − ẋ) (`OperationalSpaceController.joint_acceleration` on the
position task, the start posture as q_rest), divided by the env's `max_joint_acceleration`
and clipped. Nothing keeps the arm off the table: that is the baseline's point.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from mg_envs.core.osc import OperationalSpaceController, OSCGains
from mg_envs.core.validation import positive_number
from mg_policies.common.macro_step import MacroStepWrapper


class DirectOSC(MacroStepWrapper):
    """The tip's desired velocity as the action of an acceleration-controlled arm env.

    Args:
        env: an arm env with joint-acceleration control (`mg/PuckHit-v0`, `mg/CageReach-v0`).
        inner_steps: env steps per agent step.
        max_speed: m/s of tip velocity for a unit action component.
        tracking_gain: k_v (1/s), how fast the joint velocities follow the resolved ones.
    """

    def __init__(self, env: gym.Env, inner_steps: int = 10, max_speed: float = 1.0, tracking_gain: float = 50.0):
        self._init_tracking(env, inner_steps, max_speed, tracking_gain, {})

    def _init_tracking(self, env: gym.Env, inner_steps: int, max_speed: float, tracking_gain: float, spec: dict):
        """The tracking part of the constructor; `spec` holds a subclass's other keywords."""
        spec = {"max_speed": max_speed, "tracking_gain": tracking_gain, **spec}
        super().__init__(env, gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32), inner_steps, spec)
        inner = env.unwrapped
        if getattr(inner, "control", None) != "acceleration" or not hasattr(inner, "robot"):
            raise TypeError(f"DirectOSC needs an arm env with joint-acceleration control, got {type(inner).__name__}")
        if env.action_space.shape != (len(inner.robot.arm_joint_names),):
            raise TypeError(f"DirectOSC needs an action of the arm's joint accelerations, got {env.action_space}")
        self.max_speed = positive_number("max_speed", max_speed)
        positive_number("tracking_gain", tracking_gain)
        self.gains = OSCGains(tracking_gain=tracking_gain)
        self.osc: OperationalSpaceController | None = None
        self.velocity = np.zeros(3)

    def on_reset(self, seed: int | None) -> None:
        inner = self.env.unwrapped
        self.osc = OperationalSpaceController(
            inner.robot, "position", rest=inner.q, gains=self.gains, tool_offset=getattr(inner, "tip_offset", None)
        )
        self.velocity = np.zeros(3)

    def condition(self, action: np.ndarray) -> None:
        self.velocity = np.asarray(action, dtype=float) * self.max_speed

    def tip_velocity_for(self, obs) -> np.ndarray:
        """The tip velocity (m/s) to track at observation `obs`: the agent's."""
        return self.velocity

    def inner_action(self, obs) -> np.ndarray:
        inner = self.env.unwrapped
        acceleration = self.osc.joint_acceleration(inner.q, inner.qdot, self.tip_velocity_for(obs))
        return np.clip(acceleration / inner.max_joint_acceleration, -1.0, 1.0).astype(np.float32)
