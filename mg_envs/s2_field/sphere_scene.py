"""A render-only MuJoCo scene of the unit sphere S²: the point, the goal and demonstrations.

The model has no physics to step: the point is a mocap body moved to the env's state before
each frame, so rendering reuses `SceneRenderer` (offscreen `rgb_array` or the passive viewer).
The model is compiled on first use and is not pickled (an env rebuilds it when it renders).
"""

from __future__ import annotations

import mujoco
import numpy as np

from mg_envs.core.rendering import SceneRenderer

CAMERA = {"lookat": (0.0, 0.0, 0.1), "distance": 3.6, "azimuth": 135.0, "elevation": -30.0}
SPHERE_RGBA = (0.6, 0.7, 0.9, 0.3)
POINT_RGBA = (0.9, 0.15, 0.1, 1.0)
GOAL_RGBA = (0.1, 0.8, 0.2, 1.0)
DEMO_RGBA = (0.95, 0.6, 0.1, 0.9)
MAX_MARKERS_PER_DEMO = 40


def sphere_spec(demonstrations: np.ndarray, goal: np.ndarray, width: int, height: int) -> mujoco.MjSpec:
    """The scene: a translucent unit sphere, a goal marker, demo markers and a mocap `point`."""
    spec = mujoco.MjSpec()
    spec.visual.global_.offwidth = max(int(width), 640)
    spec.visual.global_.offheight = max(int(height), 480)
    spec.visual.quality.shadowsize = 0
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.6, 0.6, 0.6]
    world = spec.worldbody
    world.add_light(pos=[0.0, 0.0, 4.0], dir=[0.0, 0.0, -1.0], castshadow=False, diffuse=[0.7, 0.7, 0.7])
    world.add_light(pos=[3.0, 3.0, -2.0], dir=[-1.0, -1.0, 0.7], castshadow=False, diffuse=[0.4, 0.4, 0.4])
    _add_visual_sphere(world, "sphere", 1.0, SPHERE_RGBA)
    world.add_site(name="goal", pos=list(1.01 * np.asarray(goal)), size=[0.06, 0, 0], rgba=list(GOAL_RGBA))
    for d, demo in enumerate(np.asarray(demonstrations)):
        stride = max(1, int(np.ceil(len(demo) / MAX_MARKERS_PER_DEMO)))
        for i, p in enumerate(demo[::stride]):
            world.add_site(
                name=f"demo_{d}_{i}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                pos=list(1.01 * p),
                size=[0.014] * 3,
                rgba=list(DEMO_RGBA),
            )
    _add_visual_sphere(world.add_body(name="point", mocap=True), "point", 0.07, POINT_RGBA)
    return spec


def _add_visual_sphere(body: mujoco.MjsBody, name: str, radius: float, rgba: tuple) -> None:
    """A sphere geom that is only seen, never collides."""
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0], rgba=list(rgba), contype=0, conaffinity=0
    )


class SphereScene:
    """Renders the point x on the sphere with the goal and the demonstrations."""

    def __init__(self, demonstrations: np.ndarray, goal: np.ndarray, width: int, height: int, mode: str):
        self.model = sphere_spec(demonstrations, goal, width, height).compile()
        self.data = mujoco.MjData(self.model)
        self.renderer = SceneRenderer(self.model, width, height, mode, CAMERA)

    def render(self, x: np.ndarray) -> np.ndarray | None:
        self.data.mocap_pos[0] = 1.02 * np.asarray(x)
        mujoco.mj_kinematics(self.model, self.data)
        return self.renderer.render(self.data)

    def close(self) -> None:
        self.renderer.close()
