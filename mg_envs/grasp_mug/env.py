"""`mg/GraspMug-v0`: one parallel-jaw grasp of a procedural mug, tested in MuJoCo (thesis Ch. 5).

Each episode is one step (`GraspMugEnv`'s docstring has the spaces, rewards and arguments).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from mg_envs.core.rendering import SceneRenderer, check_image_size, check_render_mode
from mg_envs.core.validation import integer, validated_action
from mg_envs.grasp_mug.family import RANGES, mug_family, split
from mg_envs.grasp_mug.grasp_check import CLOSE_S, HOLD_S, LIFT_S, SHAKE_S, GraspChecker
from mg_envs.grasp_mug.mug import HANDLE_STYLES, MugShape
from mg_envs.lie.numpy_fast import so3_exp, so3_log

MAX_FAMILY_SIZE = 10_000  # mugs drawn when the env is made: 10,000 take a few seconds
REACH = 0.25  # m
MUG_SETS = ("train", "held-out", "all")
CAMERA = {"lookat": (0.0, 0.0, 0.06), "distance": 0.55, "azimuth": 135.0, "elevation": -25.0}


def checked_family(family_size: int, family_seed: int) -> list[MugShape]:
    """`mug_family(family_size, family_seed)`, its arguments checked by name: a family is at
    most `MAX_FAMILY_SIZE` mugs (drawn when the env is made; a larger one would take minutes)."""
    size = integer("family_size", family_size, 1, MAX_FAMILY_SIZE)
    return mug_family(size, integer("family_seed", family_seed))


def mug_set(family: list[MugShape], mugs: str) -> list[int]:
    """The indices of a family's `mugs`: "train", "held-out" or "all"; ValueError for another
    name or a set the family leaves empty."""
    if not isinstance(mugs, str) or mugs not in MUG_SETS:
        raise ValueError(f"mugs must be one of {MUG_SETS}, got {mugs!r}")
    training, held_out = split(family)
    indices = {"train": training, "held-out": held_out, "all": list(range(len(family)))}[mugs]
    if not indices:
        raise ValueError(f"a family of {len(family)} mugs has no {mugs!r} mugs (1 in 5 is held out)")
    return indices


def reference_pose(mug: MugShape) -> np.ndarray:
    """H_ref: the palm on the mug's axis at half its height, z (the approach) down."""
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = [0.0, 0.0, mug.height / 2]
    return pose


def action_to_pose(action: np.ndarray, mug: MugShape) -> np.ndarray:
    """p = p_ref + REACH a[:3], R = Exp(π a[3:]) R_ref (module docstring), a clipped to [-1, 1]."""
    action = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
    reference = reference_pose(mug)
    pose = np.eye(4)
    pose[:3, 3] = reference[:3, 3] + REACH * action[:3]
    pose[:3, :3] = so3_exp(math.pi * action[3:]) @ reference[:3, :3]
    return pose


def pose_to_action(pose: np.ndarray, mug: MugShape) -> np.ndarray:
    """The action of a palm pose (4x4, mug frame), the inverse of `action_to_pose`; positions
    beyond its reach are moved to its edge."""
    pose, reference = np.asarray(pose, dtype=float), reference_pose(mug)
    rotation = so3_log(pose[:3, :3] @ reference[:3, :3].T)
    action = np.concatenate([(pose[:3, 3] - reference[:3, 3]) / REACH, rotation / math.pi])
    return np.clip(action, -1.0, 1.0).astype(np.float32)


def mug_features(mug: MugShape) -> np.ndarray:
    """The observation's 11 numbers for a mug (module docstring)."""
    return np.array([
        mug.radius, mug.height, mug.wall_thickness, mug.base_thickness, mug.handle_reach, mug.handle_bottom,
        mug.handle_top, mug.handle_thickness, math.cos(mug.handle_azimuth), math.sin(mug.handle_azimuth),
        float(HANDLE_STYLES.index(mug.handle_style)),
    ])  # fmt: skip


def mug_feature_bounds() -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of `mug_features` over the family's ranges."""
    top = RANGES["height"][1]
    low = [RANGES["radius"][0], RANGES["height"][0], RANGES["wall_thickness"][0], RANGES["base_thickness"][0],
           RANGES["handle_reach"][0], 0.0, 0.0, RANGES["handle_thickness"][0], -1.0, -1.0, 0.0]  # fmt: skip
    high = [RANGES["radius"][1], top, RANGES["wall_thickness"][1], RANGES["base_thickness"][1],
            RANGES["handle_reach"][1], top, top, RANGES["handle_thickness"][1], 1.0, 1.0, 1.0]  # fmt: skip
    return np.array(low), np.array(high)


class GraspMugEnv(gym.Env):
    """One grasp of a procedural mug, tested in MuJoCo.

    ## Action Space
    `Box(-1, 1, (6,), float32)`: a normalised tangent vector a at the reference pose H_ref (the
    palm on the mug's axis at half its height, z, the approach, pointing down). The palm's
    position is p = p_ref + `REACH` · a[:3] (the mug's frame) and its rotation
    R = Exp(π a[3:]) R_ref (a rotation vector in the mug's frame): `action_to_pose`, inverse
    `pose_to_action`. Every rotation and every palm position within `REACH` (25 cm) per axis of
    the mug's middle is reachable; a sampler's 4×4 pose (the mug's frame, such as
    `mg_policies.grasp.sampling.sample_grasps`) becomes an action by `pose_to_action`.

    ## Observation Space
    `Box((11,), float64)`: the mug's dimensions (radius, height, wall and base thickness, handle
    reach, bottom, top and thickness, the handle's azimuth as cos and sin, its style 0 round /
    1 square), `mug_features`. Not a GoalEnv: its goal, a held mug, is the same in every episode.

    ## Rewards
    1 when the grasp held, else 0.

    ## Starting State
    A mug drawn (seeded) from `mugs` of the family of `family_seed`
    (`mg_envs.grasp_mug.family`: "train", "held-out" or "all" of its first `family_size` mugs),
    free-floating at the origin, upright and at rest, with gravity off until the fingers close
    (`mg_envs.grasp_mug.grasp_check`).

    ## Episode End
    After the one step (terminated): the open gripper is placed at the action's pose and the
    grasp test runs (`GraspChecker.check`: collision, close, lift 10 cm, shake). `info`:
    `success` (both pads on the mug and under 2 cm of slip in the palm's frame after lift and
    shake), `collision` (the open gripper penetrated the mug), `slip` (None where the test
    stopped before it), `carried` (the mug's displacement in the world from the fingers' closing
    to the end: a held mug ends 1-4 cm short of the 10 cm lift, the palm's weld yielding under
    its weight), `pose`, `diverged` (the physics returned non-finite state).

    ## Arguments
    - `mugs`: "train", "held-out" or "all" mugs of the family's first `family_size`.
    - `family_size`, `family_seed`: the family (`mug_family(family_size, family_seed)`; the
      defaults are those of the grasp dataset and of the shipped SE(3)-DiF).
    - `render_mode`: None or "rgb_array"; `width`, `height`: the image's size in pixels.

    ## Version History
    - v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}
    control_dt = CLOSE_S + LIFT_S + SHAKE_S + HOLD_S  # s simulated by one step: the whole grasp test

    def __init__(
        self,
        mugs: str = "train",
        family_size: int = 40,
        family_seed: int = 0,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        family = checked_family(family_size, family_seed)
        indices = mug_set(family, mugs)
        check_render_mode(render_mode, self.metadata["render_modes"])
        check_image_size(width, height)
        self.mugs, self.family, self.family_seed = mugs, family, family_seed
        self.indices = indices
        self.render_mode, self.width, self.height = render_mode, int(width), int(height)
        low, high = mug_feature_bounds()
        self.observation_space = gym.spaces.Box(low, high, dtype=np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(6,), dtype=np.float32)
        self._checkers: dict[int, GraspChecker] = {}
        self._renderer: tuple[int, SceneRenderer] | None = None  # (mug index, its renderer)
        self.mug_index = indices[0]

    @property
    def mug(self) -> MugShape:
        return self.family[self.mug_index]

    @property
    def checker(self) -> GraspChecker:
        """The grasp test of the current mug (built once per mug)."""
        if self.mug_index not in self._checkers:
            self._checkers[self.mug_index] = GraspChecker(self.mug)
        return self._checkers[self.mug_index]

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.mug_index = self.indices[int(self.np_random.integers(len(self.indices)))]
        # the open gripper shown above the mug until the grasp (in_collision places it there)
        self.checker.in_collision(action_to_pose(np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), self.mug))
        return mug_features(self.mug), {"mug_index": self.mug_index}

    def step(self, action):
        action = validated_action(action, self.action_space.shape)
        pose = action_to_pose(action, self.mug)
        outcome = self.checker.check(pose)  # it ends with the state after the test
        carried = np.array(outcome.carried)
        slip = None if math.isnan(outcome.slip) else outcome.slip
        info = {"success": outcome.success, "collision": outcome.collision, "slip": slip, "carried": carried,
                "pose": pose, "diverged": not np.isfinite(carried).all(), "mug_index": self.mug_index}  # fmt: skip
        return mug_features(self.mug), float(outcome.success), True, False, info

    # --- rendering ----------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to the constructor")
            return None
        if self._renderer is None or self._renderer[0] != self.mug_index:
            self.close()  # one renderer (~100 MB of GL buffers) at a time, for the current mug's model
            renderer = SceneRenderer(self.checker.model, self.width, self.height, self.render_mode, CAMERA)
            self._renderer = (self.mug_index, renderer)
        mujoco.mj_forward(self.checker.model, self.checker.data)
        return self._renderer[1].render(self.checker.data)

    def close(self):
        if self._renderer is not None:
            self._renderer[1].close()
        self._renderer = None

    def __getstate__(self):
        return {**self.__dict__, "_renderer": None}
