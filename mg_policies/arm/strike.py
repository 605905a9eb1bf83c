"""`PuckStrike`: a scripted operational-space strike for `mg/PuckHit-v0`, the hand-made expert
the learned structured policies are measured against.

From the observation (the mallet tip x_ee, the puck, the target) the policy picks a desired tip
velocity v and turns it into joint accelerations by operational-space control on the tip's
position (`mg_envs.core.osc`, the tip as a tool offset, the start posture in the null space):

1. **approach**: to a point `HOVER` above the strike point, then down onto it: the strike point
   lies `BACKOFF` behind the puck on the line from the target through the puck, the tip
   `STRIKE_HEIGHT` above the table (its 2 cm cap 1 cm clear of it); v = gain·(p − x_ee),
   at most `APPROACH_SPEED`;
2. **strike**: once within 1 cm of the strike point, the tip runs through the puck towards the
   target at v_s = `STRIKE_GAIN`·sqrt(2 μ g d) (d the puck-to-target distance: a puck leaving at
   sqrt(2 μ g d) stops after d; the gain absorbs the impact's loss), keeping its height;
3. **retreat**: `FOLLOW_THROUGH` past the puck's position at the strike, back up to the hover
   height and hold there.

It never touched the table in the first 8 seeds and put the puck to rest in the target in 4 of
them; the others stopped 15-30 cm short or glanced off: the arm's acceleration limit (10 rad/s²)
caps the tip's speed over the run-up (gains 1.0-1.5 and run-ups of 8-20 cm did no better).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np

from mg_envs.core.osc import OperationalSpaceController
from mg_envs.puck_hit import scene

HOVER = 0.08  # m above the strike point
BACKOFF = 0.08  # m from the puck's centre to the strike point
STRIKE_HEIGHT = 0.03  # m of the tip's centre above the table
APPROACH_GAIN, APPROACH_SPEED = 4.0, 0.5  # 1/s, m/s
STRIKE_GAIN = 1.0
FOLLOW_THROUGH = 0.06  # m past the puck
REACHED = 0.01  # m


class PuckStrike:
    """`policy(obs) -> action` for an unwrapped or wrapped `mg/PuckHit-v0` (module docstring)."""

    def __init__(self, env: gym.Env):
        inner = env.unwrapped
        if not hasattr(inner, "puck_position"):
            raise TypeError(f"PuckStrike drives mg/PuckHit-v0, got {type(inner).__name__}")
        self.env = inner
        self.osc = OperationalSpaceController(inner.robot, "position", rest=inner.q, tool_offset=inner.tip_offset)
        self.reset()

    def reset(self) -> None:
        self.phase, self.strike_end = "approach", None

    def _targets(self, puck: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """(strike point, strike direction, strike speed) for the puck and target now."""
        way = (target - puck) * [1.0, 1.0, 0.0]
        direction = way / max(np.linalg.norm(way), 1e-9)
        point = puck - BACKOFF * direction
        point[2] = scene.TABLE_TOP + STRIKE_HEIGHT
        speed = STRIKE_GAIN * math.sqrt(2 * scene.PUCK_FRICTION[0] * 9.81 * np.linalg.norm(way))
        return point, direction, speed

    def _velocity(self, obs: np.ndarray) -> np.ndarray:
        tip, puck, target = obs[:3], obs[3:6], obs[15:18]
        if self.phase == "approach":
            point, direction, speed = self._targets(puck, target)
            above = point + [0.0, 0.0, HOVER]
            horizontal = np.linalg.norm((tip - point)[:2])
            aim = point if horizontal < REACHED else above
            if np.linalg.norm(tip - point) < REACHED:
                self.phase, self.direction, self.speed = "strike", direction, speed
                self.strike_end = puck + FOLLOW_THROUGH * direction
                self.height = point[2]
            else:
                velocity = APPROACH_GAIN * (aim - tip)
                return velocity * min(1.0, APPROACH_SPEED / max(np.linalg.norm(velocity), 1e-9))
        if self.phase == "strike":
            if (tip - self.strike_end) @ self.direction > 0:
                self.phase = "retreat"
            else:
                velocity = self.speed * self.direction
                velocity[2] = APPROACH_GAIN * (self.height - tip[2])
                return velocity
        hold = self.strike_end + [0.0, 0.0, HOVER]
        velocity = APPROACH_GAIN * (hold - tip)
        return velocity * min(1.0, APPROACH_SPEED / max(np.linalg.norm(velocity), 1e-9))

    def __call__(self, obs) -> np.ndarray:
        observation = obs["observation"] if isinstance(obs, dict) else np.asarray(obs)
        inner = self.env
        acceleration = self.osc.joint_acceleration(inner.q, inner.qdot, self._velocity(observation))
        return np.clip(acceleration / inner.max_joint_acceleration, -1.0, 1.0).astype(np.float32)


def puck_strike_policy(env: gym.Env, seed: int) -> PuckStrike:
    """The runner's factory (`training.runner`); deterministic, `seed` is unused."""
    return PuckStrike(env)
