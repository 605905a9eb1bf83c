"""Parallel-jaw grasp candidates on a mug by antipodal sampling on its SDF.

1. **surface points**: points drawn uniformly in a box around the mug, projected onto the
   surface along the SDF's gradient (x ← x − sdf(x)·∇sdf(x), a few times; the SDF is exact
   outside, so one step lands an outside point on the surface), with the outward normals;
2. **antipodal pairs**: from each surface point p the closing line runs into the material
   along −n; its exit q is where the SDF turns positive again (`WIDTH_STEP` marching, then
   bisection); the pair is kept when the width |q − p| fits between the open pads with
   `CLEARANCE` to spare, and q's normal lies within the friction cone (`FRICTION`) around −n;
3. **grasp poses**: the tool centre point at the pair's midpoint shifted up to `DEPTH` along
   the approach, the closing axis (palm y) along n, the approach (palm z) drawn uniformly
   around it; the palm `TCP_OFFSET` behind the tool centre point.

The candidates still have to pass the collision check and the grasp test
(`mg_envs.grasp_mug.grasp_check`).
"""

from __future__ import annotations

import numpy as np

from mg_envs.grasp_mug.grasp_check import TCP_OFFSET
from mg_envs.grasp_mug.mug import MugShape

OPENING = 0.08  # m between the open pads (assets/gripper.xml)
CLEARANCE = 0.004  # m left on each side of the pair when the gripper is open
FRICTION = 0.5  # the friction coefficient that sets the antipodal cone
WIDTH_STEP = 5e-4  # m of marching along the closing line
DEPTH = 0.015  # m: the pair sits up to this far from the pads' centre along the approach
GRADIENT_STEP = 1e-6


def sdf_normals(mug: MugShape, points: np.ndarray) -> np.ndarray:
    """Unit gradients of the SDF at (N, 3) points, by central differences (nan where the
    gradient vanishes: on the medial axis of a piece, where its faces tie)."""
    offsets = np.eye(3) * GRADIENT_STEP
    gradient = np.stack(
        [(mug.sdf(points + offset) - mug.sdf(points - offset)) / (2 * GRADIENT_STEP) for offset in offsets], -1
    )
    norm = np.linalg.norm(gradient, axis=-1, keepdims=True)
    return np.divide(gradient, norm, out=np.full_like(gradient, np.nan), where=norm > 0)


def surface_points(mug: MugShape, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(points, outward normals), each (≤ count, 3), on the mug's surface (module docstring)."""
    reach = mug.bounding_radius()
    center = np.array([0.0, 0.0, mug.height / 2])
    points = center + rng.uniform(-1.0, 1.0, (count, 3)) * [reach, reach, mug.height / 2 + 0.01]
    for _ in range(4):
        points = points - mug.sdf(points)[:, None] * sdf_normals(mug, points)
        points = points[np.isfinite(points).all(axis=1)]
    points = points[np.abs(mug.sdf(points)) < 1e-6]  # inside, the union's SDF is a bound: a few do not land
    normals = sdf_normals(mug, points)
    finite = np.isfinite(normals).all(axis=1)
    return points[finite], normals[finite]


def closing_exits(mug: MugShape, points: np.ndarray, normals: np.ndarray, max_width: float) -> np.ndarray:
    """The width from each surface point to where the line along −normal leaves the material
    (nan when it does not within `max_width`)."""
    widths = np.arange(WIDTH_STEP, max_width + WIDTH_STEP, WIDTH_STEP)
    samples = points[:, None, :] - widths[None, :, None] * normals[:, None, :]
    outside = mug.sdf(samples) > 0
    found = outside.any(axis=1)
    first = np.argmax(outside, axis=1)
    low = np.where(first > 0, widths[np.maximum(first - 1, 0)], 0.0)
    high = widths[first]
    for _ in range(20):  # bisection to ~WIDTH_STEP / 1e6
        middle = (low + high) / 2
        out = mug.sdf(points - middle[:, None] * normals) > 0
        high, low = np.where(out, middle, high), np.where(out, low, middle)
    return np.where(found, high, np.nan)


def antipodal_pairs(mug: MugShape, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(midpoints, closing axes) of the antipodal pairs among `count` surface points."""
    points, normals = surface_points(mug, count, rng)
    max_width = OPENING - 2 * CLEARANCE
    widths = closing_exits(mug, points, normals, max_width)
    keep = np.isfinite(widths)
    points, normals, widths = points[keep], normals[keep], widths[keep]
    exits = points - widths[:, None] * normals
    cone = np.cos(np.arctan(FRICTION))
    antipodal = np.einsum("ij,ij->i", sdf_normals(mug, exits), -normals) >= cone
    return ((points + exits) / 2)[antipodal], normals[antipodal]


def grasp_poses(midpoints: np.ndarray, axes: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, 4, 4) palm poses for pairs (module docstring, step 3)."""
    count = len(midpoints)
    helper = np.where(np.abs(axes[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    first = np.cross(axes, helper)
    first /= np.linalg.norm(first, axis=-1, keepdims=True)
    second = np.cross(axes, first)
    angle = rng.uniform(0.0, 2 * np.pi, count)
    approach = np.cos(angle)[:, None] * first + np.sin(angle)[:, None] * second
    tcp = midpoints - rng.uniform(-DEPTH, DEPTH, count)[:, None] * approach
    poses = np.tile(np.eye(4), (count, 1, 1))
    poses[:, :3, 0] = np.cross(axes, approach)
    poses[:, :3, 1] = axes
    poses[:, :3, 2] = approach
    poses[:, :3, 3] = tcp - TCP_OFFSET * approach
    return poses


def grasp_candidates(mug: MugShape, count: int, rng: np.random.Generator) -> np.ndarray:
    """About `count` candidate palm poses (fewer where surface points have no antipodal partner)."""
    midpoints, axes = antipodal_pairs(mug, count, rng)
    return grasp_poses(midpoints, axes, rng)
