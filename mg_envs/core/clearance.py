"""`ClearanceChecker`: how far a robot keeps from the scene's obstacles and from itself.

MuJoCo's own collision detection measures the distances, on a copy of the scene whose geoms all
carry a contact margin (`margin`, 20 cm by default): every pair of geoms closer than the margin
becomes a contact whose `dist` is their distance, and farther pairs count as `margin`. The
planners and start samplers of the tasks check their configurations by it.
"""

from __future__ import annotations

from copy import deepcopy

import mujoco
import numpy as np

DEFAULT_MARGIN = 0.2  # m: clearances up to 20 cm can be asked


class ClearanceChecker:
    """The robot's clearances at q: the smallest distance between a robot geom and an obstacle
    geom, and between two of its own non-adjacent links (MuJoCo excludes parent and child).

    Args:
        model: the task's compiled scene (not modified: the checker works on a copy).
        qpos_ids: the robot's joint addresses in `qpos`.
        obstacles: name prefixes of the obstacle geoms.
        ignored: name prefixes of geoms the checker leaves out (their contacts are disabled in
            its copy), e.g. a floor far below the arm or the balls of the pouring task.
        margin: the contact margin of the copy.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        qpos_ids: np.ndarray,
        obstacles: tuple[str, ...],
        ignored: tuple[str, ...] = (),
        margin: float = DEFAULT_MARGIN,
    ):
        self.margin = float(margin)
        self.model = _with_margins(model, self.margin)
        self.data = mujoco.MjData(self.model)
        self.qpos_ids = np.asarray(qpos_ids)
        names = [self.model.geom(g).name for g in range(self.model.ngeom)]
        self._obstacle = np.array([name.startswith(tuple(obstacles)) for name in names])
        for g, name in enumerate(names):
            if ignored and name.startswith(tuple(ignored)):
                self.model.geom_contype[g] = self.model.geom_conaffinity[g] = 0

    def _collide(self, q: np.ndarray) -> np.ndarray:
        """The contacts' distances at q (their geoms in `self.data.contact.geom`)."""
        self.data.qpos[self.qpos_ids] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        return self.data.contact.dist

    def _split(self, distances: np.ndarray) -> tuple[float, float]:
        on_obstacle = self._obstacle[self.data.contact.geom].any(axis=1)
        obstacles, links = distances[on_obstacle], distances[~on_obstacle]
        return (
            float(min(obstacles.min(), self.margin)) if len(obstacles) else self.margin,
            float(min(links.min(), self.margin)) if len(links) else self.margin,
        )

    def clearances(self, q: np.ndarray) -> tuple[float, float]:
        """(to the obstacles, between the robot's links) at q, in metres."""
        distances = self._collide(q)
        return self._split(distances) if len(distances) else (self.margin, self.margin)

    def distance(self, q: np.ndarray) -> float:
        """The smaller of the two clearances at q."""
        return min(self.clearances(q))

    def is_clear(self, q: np.ndarray, obstacles: float, links: float | None = None) -> bool:
        """Whether the robot keeps `obstacles` from the obstacles and `links` (default
        `obstacles`) between its links."""
        links = obstacles if links is None else links
        distances = self._collide(q)
        if not len(distances) or distances.min() >= max(obstacles, links):
            return True  # the common case, without splitting the contacts
        to_obstacles, between_links = self._split(distances)
        return to_obstacles >= obstacles and between_links >= links


def _with_margins(model: mujoco.MjModel, margin: float) -> mujoco.MjModel:
    """A copy of `model` whose geoms all carry the contact margin `margin`. Its midphase is off:
    MuJoCo's midphase (the bounding-volume tree of a body's geoms, e.g. the world's walls) tests
    the geoms' boxes without their margins, and so skipped the peg 2 mm from the hole's bottom."""
    copy = deepcopy(model)
    copy.geom_margin[:] = margin
    copy.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
    return copy
