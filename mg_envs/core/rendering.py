"""Offscreen (`rgb_array`) and on-screen (`human`) rendering of a MuJoCo scene.

Offscreen rendering needs an OpenGL backend: on a machine without a display set
`MUJOCO_GL=egl` (or `osmesa`) before importing mujoco; `mg_envs` sets `egl` when neither
`MUJOCO_GL` nor `DISPLAY` is set. The renderer is created on first use, so an env that is
never rendered holds no GL context, and it is dropped when the env is pickled.
"""

from __future__ import annotations

import os
import sys

import mujoco
import numpy as np

from mg_envs.core.validation import integer

DEFAULT_CAMERA = {"lookat": (0.35, 0.05, 0.35), "distance": 1.9, "azimuth": 200.0, "elevation": -32.0}


def check_render_mode(render_mode: str | None, render_modes: list[str]) -> None:
    """Reject an unknown render mode, and `human` where no window can open: on Linux without
    `DISPLAY` or `WAYLAND_DISPLAY` MuJoCo's viewer would end the whole Python process."""
    if render_mode is not None and (not isinstance(render_mode, str) or render_mode not in render_modes):
        raise ValueError(f"render_mode must be one of {render_modes}, got {render_mode!r}")
    headless = sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if render_mode == "human" and headless:
        raise RuntimeError(
            "render_mode='human' needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set; "
            "use render_mode='rgb_array' for images on a machine without one"
        )


def check_image_size(width: int, height: int, max_width: int | None = None, max_height: int | None = None) -> None:
    """Reject image sizes that are not whole numbers of pixels >= 1 (by name), or beyond the
    model's offscreen buffer."""
    integer("width", width, 1)
    integer("height", height, 1)
    if max_width is not None and (width > max_width or height > max_height):
        raise ValueError(f"width x height {width} x {height} exceeds the offscreen buffer {max_width} x {max_height}")


class SceneRenderer:
    """Renders `model` from a free camera (keys of DEFAULT_CAMERA override its pose)."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int, mode: str, camera: dict | None = None):
        self.model, self.width, self.height, self.mode = model, width, height, mode
        self.camera = {**DEFAULT_CAMERA, **(camera or {})}
        self._offscreen = None
        self._viewer = None

    def _free_camera(self) -> mujoco.MjvCamera:
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.lookat[:] = self.camera["lookat"]
        camera.distance, camera.azimuth, camera.elevation = (
            self.camera["distance"],
            self.camera["azimuth"],
            self.camera["elevation"],
        )
        return camera

    def render(self, data: mujoco.MjData) -> np.ndarray | None:
        if self.mode == "rgb_array":
            if self._offscreen is None:
                self._offscreen = mujoco.Renderer(self.model, height=self.height, width=self.width)
            self._offscreen.update_scene(data, camera=self._free_camera())
            return self._offscreen.render().copy()
        if self._viewer is None:
            from mujoco import viewer  # needs a display; imported only for human rendering

            self._viewer = viewer.launch_passive(self.model, data)
        self._viewer.sync()
        return None

    def close(self) -> None:
        if self._offscreen is not None:
            self._offscreen.close()
        if self._viewer is not None:
            self._viewer.close()
        self._offscreen = self._viewer = None

    def __getstate__(self):
        return {**self.__dict__, "_offscreen": None, "_viewer": None}
