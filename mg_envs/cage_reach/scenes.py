"""Reaching scenes: obstacle spheres and a target pose, from a bundled name, a dict or a JSON file.

Format (robot base frame, metres and radians; roll-pitch-yaw as R = Rz(yaw) Ry(pitch) Rx(roll)):

    {"obstacles": [{"center": [x, y, z], "radius": r}, ...],
     "target": {"position": [x, y, z], "orientation_rpy": [roll, pitch, yaw]}}

`orientation_rpy` may be left out (default: flange pointing down, [pi, 0, 0]).
"""

from __future__ import annotations

import json
import math
import numbers
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from mg_envs.cage_reach.scene_generator import SCENE_DIR
from mg_envs.core.scene import Obstacle
from mg_envs.errors import SceneError
from mg_envs.robots import Robot

BUNDLED_SCENES = ("one_obstacle", "three_obstacles", "cross", "double_cross", "cage_1", "cage_2")
DEFAULT_RPY = (math.pi, 0.0, 0.0)


@dataclass(frozen=True)
class ReachScene:
    name: str
    obstacles: tuple[Obstacle, ...]
    target_position: np.ndarray
    target_rotation: np.ndarray


def _vector(value: Any, where: str, source: str) -> np.ndarray:
    try:
        vector = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        vector = np.array([np.nan])
    if vector.shape != (3,) or not np.all(np.isfinite(vector)):
        raise SceneError(f"scene {source}: {where} must be 3 finite numbers, got {value!r}")
    return vector


def _obstacle(entry: Any, index: int, source: str) -> Obstacle:
    if not isinstance(entry, dict) or set(entry) != {"center", "radius"}:
        raise SceneError(
            f"scene {source}: obstacles[{index}] must be {{'center': [x, y, z], 'radius': r}}, got {entry!r}"
        )
    radius = entry["radius"]
    is_number = isinstance(radius, numbers.Real) and not isinstance(radius, (bool, np.bool_))
    if not is_number or not (0 < radius < math.inf):
        raise SceneError(f"scene {source}: obstacles[{index}].radius must be a positive number, got {radius!r}")
    return Obstacle(tuple(_vector(entry["center"], f"obstacles[{index}].center", source)), float(radius))


def parse_scene(document: Any, source: str = "<dict>") -> ReachScene:
    """Validate a scene document and turn it into a ReachScene."""
    if not isinstance(document, dict) or not {"obstacles", "target"} <= set(document):
        raise SceneError(f"scene {source}: expected a dict with keys 'obstacles' and 'target'")
    unknown = set(document) - {"obstacles", "target", "name"}
    if unknown:
        raise SceneError(f"scene {source}: unknown keys {sorted(unknown)}")
    if not isinstance(document["obstacles"], list):
        raise SceneError(f"scene {source}: 'obstacles' must be a list")
    obstacles = tuple(_obstacle(entry, i, source) for i, entry in enumerate(document["obstacles"]))
    target = document["target"]
    if not isinstance(target, dict) or "position" not in target or set(target) - {"position", "orientation_rpy"}:
        raise SceneError(f"scene {source}: 'target' must be {{'position': [...], 'orientation_rpy': [...]}}")
    position = _vector(target["position"], "target.position", source)
    rpy = _vector(target.get("orientation_rpy", DEFAULT_RPY), "target.orientation_rpy", source)
    return ReachScene(document.get("name", source), obstacles, position, pin.rpy.rpyToMatrix(*rpy))


def load_scene(scene: str | os.PathLike | dict) -> ReachScene:
    """A bundled scene by name, a scene dict, or the path of a scene JSON file."""
    if isinstance(scene, dict):
        return parse_scene(scene)
    if str(scene) in BUNDLED_SCENES:
        path, name = SCENE_DIR / f"{scene}.json", str(scene)
    else:
        path, name = Path(scene), str(scene)
        if path.suffix != ".json" or not path.is_file():
            raise SceneError(f"scene must be one of {BUNDLED_SCENES}, a dict or an existing .json file; got {scene!r}")
    try:
        document = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise SceneError(f"scene {name}: not valid JSON ({error})") from error
    return parse_scene({**document, "name": name} if isinstance(document, dict) else document, name)


def reach_sphere(robot: Robot) -> tuple[np.ndarray, float]:
    """The sphere that holds every end-effector position of the arm: centred at its shoulder
    (the origin of the second joint, the first that moves the upper arm) with the radius of the
    straight arm (q = 0), the farthest the end effector gets from the shoulder."""
    pin.forwardKinematics(robot.pin_model, robot.pin_data, np.zeros(robot.nq))
    shoulder = robot.pin_data.oMi[2].translation.copy()
    return shoulder, float(np.linalg.norm(robot.fk(np.zeros(robot.nq))[:3, 3] - shoulder))


def check_reachable(scene: ReachScene, robot: Robot) -> None:
    """SceneError unless the arm can reach the target: above the floor (z > 0), within the arm's
    reach sphere, and outside every obstacle."""
    target = scene.target_position
    if target[2] <= 0.0:
        raise SceneError(f"scene {scene.name}: the target {target.tolist()} is not above the floor (z > 0)")
    shoulder, reach = reach_sphere(robot)
    distance = float(np.linalg.norm(target - shoulder))
    if distance > reach:
        raise SceneError(
            f"scene {scene.name}: the target {target.tolist()} is out of reach: {distance:.3f} m from the "
            f"shoulder at {np.round(shoulder, 3).tolist()}, the arm reaches {reach:.3f} m"
        )
    for index, obstacle in enumerate(scene.obstacles):
        if np.linalg.norm(target - obstacle.center) < obstacle.radius:
            raise SceneError(f"scene {scene.name}: the target {target.tolist()} is inside obstacles[{index}]")
