"""`mg/S2VectorField-v0`: a point on the sphere S² moves by tangent velocities to an attractor."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from mg_envs.core.goal_env import GoalEnv
from mg_envs.core.rendering import check_image_size, check_render_mode
from mg_envs.core.validation import validated_action
from mg_envs.lie import s2
from mg_envs.lie.numpy_fast import s2_distance, s2_step
from mg_envs.s2_field.lasa import NORTH_POLE, SphereDemonstrations, lasa_on_sphere, sphere_demonstrations, unit_vector
from mg_envs.s2_field.sphere_scene import SphereScene

STARTS = ("demo", "uniform")
SUCCESS_TOLERANCE = 0.01  # rad
MAX_SPEED = 6.0  # rad/s per ambient component; the fastest LASA demo (PShape) needs 5.4


class S2VectorFieldEnv(GoalEnv):
    """A point on the unit sphere S² driven by tangent velocities to an attractor (the goal).

    The stable-vector-field task of the thesis (Sec. 3.4.1): LASA handwriting motions mapped
    onto S² by the exponential map at the goal (`mg_envs.s2_field.lasa.lasa_on_sphere`, LieFlows'
    preprocessing) are the demonstrations, available as `env.unwrapped.demonstrations`
    (a `SphereDemonstrations`: positions (n_demos, n_points, 3), velocities, dt, goal), so a
    policy can be learnt from the env; the agent or a stable vector field then drives the point
    from a start to the goal. There is no MuJoCo physics: the state is integrated exactly.

    ## Action Space
    `Box(-1, 1, (3,), float32)`: an ambient velocity, clipped to [-1, 1] and scaled by
    `max_speed` (rad/s per component), projected onto the tangent plane at the point x,
    P_x v = v - (x·v)x. The point moves along the geodesic, x <- Exp_x(dt · P_x v),
    renormalised, in float64 (`mg_envs.lie.s2.step`, by its numpy copy
    `mg_envs.lie.numpy_fast.s2_step`): it stays on the sphere to ~1e-16.
    A NaN or infinite action raises `ValueError`.

    ## Observation Space
    `Dict` (a `GoalEnv`), each `Box(-1, 1, (3,), float64)`:
    - `observation`: the point x, a unit 3-vector.
    - `achieved_goal`: x again.
    - `desired_goal`: the goal (attractor) g, a unit 3-vector.

    ## Rewards
    `-d(x, g)`, the geodesic distance (rad, in [0, π]) from the point to the goal after the
    step; `compute_reward` is vectorised over leading dimensions (for HER). `info["distance"]`
    holds d.

    ## Starting State
    - `start="demo"` (default): the first point of a demonstration chosen uniformly, moved by a
      tangent offset drawn from N(0, `start_noise`² I₂) (rad) in the frame
      `mg_envs.lie.s2.tangent_basis` of that point.
    - `start="uniform"`: uniform on S² (a normalised standard Gaussian).
    `reset(options={"state": x})` starts at the point x instead (normalised). All randomness
    comes from `self.np_random`.

    ## Episode End
    Never terminates; truncated after 1000 steps (10 s at the default dt, four times the
    2.5 s of the demonstrations; from `register`). Success (`info["success"]`, also
    `info["is_success"]` for SB3): the point within `success_tolerance` (default 0.01 rad) of
    the goal. Reaching the goal does not end the episode.

    ## Arguments
    - `shape`: a LASA shape name (`mg_envs.s2_field.lasa.LASA_SHAPES`), default `"NShape"`
      (the shape of LieFlows' S² script); `None` when `demonstrations` is given.
    - `demonstrations`: the user's own demonstrations instead of LASA: a nested list
      (n_demos, T, 3) of unit vectors, or the path of a `.npy` array of that shape or of a
      `.npz` with `positions` (and optionally `dt`); each must end at `goal` (within 0.05 rad).
    - `goal`: the attractor, a 3-vector (normalised), default the north pole (0, 0, 1).
    - `n_demos`, `n_points`: LASA demonstrations kept (of 7) and points per demonstration
      (defaults 3 and 250, LieFlows'); their time step is 0.01 s.
    - `start`: `"demo"` or `"uniform"`; `start_noise`: rad (default 0.05).
    - `dt`: seconds per step (default 0.01); `max_speed`: rad/s for a unit action component
      (default 6); `success_tolerance`: rad (default 0.01).
    - `render_mode`: `None`, `"rgb_array"` or `"human"` (MuJoCo, offscreen for `rgb_array`:
      a translucent sphere, the point in red, the goal in green, demonstrations as orange dots);
      `width`, `height`: image size.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}
    failure_flags: tuple[str, ...] = ()  # the point cannot fail: it moves exactly on the sphere

    def __init__(
        self,
        shape: str | None = "NShape",
        demonstrations: str | list | None = None,
        goal=NORTH_POLE,
        n_demos: int = 3,
        n_points: int = 250,
        start: str = "demo",
        start_noise: float = 0.05,
        dt: float = 0.01,
        max_speed: float = MAX_SPEED,
        success_tolerance: float = SUCCESS_TOLERANCE,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        if start not in STARTS:
            raise ValueError(f"start must be one of {STARTS}, got {start!r}")
        check_render_mode(render_mode, self.metadata["render_modes"])
        check_image_size(width, height)  # the sphere scene's offscreen buffer grows to fit
        finite = all(math.isfinite(value) for value in (dt, max_speed, success_tolerance, start_noise))
        if not (finite and dt > 0 and max_speed > 0 and success_tolerance > 0 and start_noise >= 0):
            raise ValueError(
                "dt, max_speed and success_tolerance must be finite and positive and start_noise finite and >= 0, "
                f"got dt={dt}, max_speed={max_speed}, success_tolerance={success_tolerance}, start_noise={start_noise}"
            )
        self.goal = unit_vector(goal, "goal")
        self.demonstrations: SphereDemonstrations = self._demonstrations(shape, demonstrations, n_demos, n_points)
        self.shape = shape
        self.start, self.start_noise = start, float(start_noise)
        self.dt, self.max_speed, self.success_tolerance = float(dt), float(max_speed), float(success_tolerance)
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        self.metadata = {**self.metadata, "render_fps": max(1, int(round(1.0 / self.dt)))}
        unit_box = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float64)
        self.observation_space = gym.spaces.Dict(
            {"observation": unit_box, "achieved_goal": unit_box, "desired_goal": unit_box}
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.x = self.demonstrations.positions[0, 0].copy()
        self._scene: SphereScene | None = None

    def _demonstrations(self, shape, demonstrations, n_demos: int, n_points: int) -> SphereDemonstrations:
        if demonstrations is None:
            if shape is None:
                raise ValueError("give a LASA `shape` or your own `demonstrations`")
            return lasa_on_sphere(shape, goal=self.goal, n_demos=n_demos, n_points=n_points)
        if shape is not None:
            raise ValueError("pass shape=None with your own `demonstrations` (they replace the LASA shape)")
        dt = 0.01
        if isinstance(demonstrations, str):
            loaded = np.load(demonstrations)
            if isinstance(loaded, np.lib.npyio.NpzFile):
                positions, dt = loaded["positions"], float(loaded["dt"]) if "dt" in loaded else dt
            else:
                positions = loaded
        else:
            positions = demonstrations
        return sphere_demonstrations(positions, dt=dt, goal=self.goal)

    # --- reset and step -----------------------------------------------------------------------
    def _draw_start(self) -> np.ndarray:
        if self.start == "uniform":
            return unit_vector(self.np_random.standard_normal(3), "start")
        starts = self.demonstrations.positions[:, 0]
        x0 = starts[self.np_random.integers(len(starts))]
        offset = self.np_random.normal(0.0, self.start_noise, 2) if self.start_noise > 0 else np.zeros(2)
        x = s2.exp_coords(torch.from_numpy(x0.copy()), torch.from_numpy(offset)).numpy()
        return x / np.linalg.norm(x)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        state = (options or {}).get("state")
        self.x = unit_vector(state, "options['state']") if state is not None else self._draw_start()
        if self.render_mode == "human":
            self.render()
        return self._get_obs(), self._get_info()

    def step(self, action):
        action = validated_action(action, self.action_space.shape)
        self.x = s2_step(self.x, self.max_speed * np.clip(action, -1.0, 1.0), self.dt)
        obs, info = self._get_obs(), self._get_info()
        reward = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], info))
        if self.render_mode == "human":
            self.render()
        return obs, reward, False, False, info

    def _get_obs(self) -> dict[str, np.ndarray]:
        x = np.clip(self.x, -1.0, 1.0)
        return {"observation": x.copy(), "achieved_goal": x.copy(), "desired_goal": self.goal.copy()}

    def _get_info(self) -> dict[str, Any]:
        distance = float(s2_distance(self.x, self.goal))
        success = distance < self.success_tolerance
        return {"distance": distance, "success": success, "is_success": success}

    # --- GoalEnv ------------------------------------------------------------------------------
    def compute_reward(self, achieved_goal, desired_goal, info):
        """-geodesic distance (rad), vectorised over leading dimensions (for HER)."""
        return -s2_distance(achieved_goal, desired_goal)

    def compute_terminated(self, achieved_goal, desired_goal, info):
        return False

    def compute_truncated(self, achieved_goal, desired_goal, info):
        return False

    # --- rendering ----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to the constructor")
            return None
        if self._scene is None:
            self._scene = SphereScene(
                self.demonstrations.positions, self.goal, self.width, self.height, self.render_mode
            )
        return self._scene.render(self.x)

    def close(self):
        if self._scene is not None:
            self._scene.close()
            self._scene = None

    def __getstate__(self):
        return {**self.__dict__, "_scene": None}
