"""Generates the six reaching scenes of `mg/CageReach-v0` (thesis Sec. 4.5.2, Tables 4.2-4.3).

Every scene shares one target position and one start region (see `mg_envs.cage_reach.env`):
the arm starts high on its left (+y), with the flange near (0.18, 0.46, 0.82), and reaches a
target low in front-right at (0.55, -0.3, 0.3) (low enough that the forearm can slope down
into a cage around it). Obstacles sit on the straight line between the two, so straight-line
motion collides, and grow harder scene by scene:

- one_obstacle: one large sphere at the midpoint.
- three_obstacles: a row of three spheres across the line, the middle one on it, 55 % of the
  way (nearer the start, the row reaches into the start region).
- cross: a plus-shaped wall across the line 65 % of the way, its centre 13 cm off the line
  (13 spheres).
- double_cross: that cross and a second one at 45 %, turned 45 degrees and 40 cm off the
  line on the other side, narrowing the way around the first (26 spheres). (At 55 % and 25 cm
  the second cross pinned the forearm 1-2 cm short of the target: no method reached it.)
- cage_1: the target inside an open-topped cage of three square rings, 0.4 m wide (36 spheres).
- cage_2: a denser cage with a visor on the start side (62 spheres).

The 6-D goal's orientation (`target_rpy`): pointing down into the cages, whose tops are open;
along the start-target line in the other four scenes, the pose of an arm that reaches straight
at the target.

Run `python -m mg_envs.cage_reach.scene_generator` to rewrite `assets/cage_scenes/*.json`;
`tests/mg_envs/cage_reach/test_cage_reach.py` checks that the committed files are what this module makes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin

from mg_envs.robots import ASSETS

SCENE_DIR = ASSETS / "cage_scenes"
START_FLANGE = np.array([0.18, 0.46, 0.82])
TARGET = np.array([0.55, -0.3, 0.3])
CAGE_HALF_WIDTH = 0.2
DOWN_RPY = [np.pi, 0.0, -np.pi / 2]  # flange z axis pointing down, x axis along -y
CAGES = ("cage_1", "cage_2")


def _along_line(fraction: float) -> np.ndarray:
    """The point `fraction` of the way from the start flange to the target."""
    return START_FLANGE + fraction * (TARGET - START_FLANGE)


def _line_frame() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors: two spanning the plane across the start-target line (horizontal
    `across`, then `up`), and the line's direction."""
    direction = (TARGET - START_FLANGE) / np.linalg.norm(TARGET - START_FLANGE)
    across = np.cross(direction, [0.0, 0.0, 1.0])
    across /= np.linalg.norm(across)
    return across, np.cross(across, direction), direction


def _cross(center, across, up, arm_length=0.3, spacing=0.1, radius=0.05, angle=0.0):
    u = np.cos(angle) * across + np.sin(angle) * up
    v = -np.sin(angle) * across + np.cos(angle) * up
    offsets = np.arange(spacing, arm_length + 1e-9, spacing)
    centers = [center] + [center + s * d * o for d in (u, v) for s in (1, -1) for o in offsets]
    return [(c, radius) for c in centers]


def _ring(height, half_width, per_side, radius):
    """Spheres on a horizontal square around the target, `per_side` gaps on each side."""
    t = np.linspace(-half_width, half_width, per_side + 1)
    edge = [(x, -half_width) for x in t[:-1]] + [(half_width, y) for y in t[:-1]]
    edge += [(x, half_width) for x in t[:0:-1]] + [(-half_width, y) for y in t[:0:-1]]
    return [(TARGET + [x, y, height], radius) for x, y in edge]


def scenes() -> dict[str, list[tuple[np.ndarray, float]]]:
    """Scene name -> list of obstacle (centre, radius)."""
    across, up, _ = _line_frame()
    # the crosses sit off the line's centre: a wall met dead centre is a symmetric trap
    cross = _cross(_along_line(0.65) + 0.1 * across + 0.08 * up, across, up)
    second_cross = _cross(_along_line(0.45) - 0.4 * across, across, up, angle=np.pi / 4)
    rings = (-0.1, 0.0, 0.1)
    visor = [
        (TARGET + [x, CAGE_HALF_WIDTH + 0.07 * k, rings[-1] + 0.07 * k], 0.045)
        for k in (1, 2)
        for x in np.linspace(-CAGE_HALF_WIDTH, CAGE_HALF_WIDTH, 7)
    ]
    return {
        "one_obstacle": [(_along_line(0.5), 0.12)],
        "three_obstacles": [
            (_along_line(0.55) + offset * across + 0.05 * abs(offset) * up, 0.09) for offset in (-0.22, 0.0, 0.22)
        ],
        "cross": cross,
        "double_cross": cross + second_cross,
        "cage_1": [s for h in rings for s in _ring(h, CAGE_HALF_WIDTH, 3, 0.05)],
        "cage_2": [s for h in rings for s in _ring(h, CAGE_HALF_WIDTH, 4, 0.05)] + visor,
    }


def approach_rpy() -> list[float]:
    """Roll-pitch-yaw of a flange whose z axis points along the start-to-target line (x axis
    horizontal): the pose an arm arrives in when it reaches straight at the target."""
    across, _, direction = _line_frame()
    x_axis = -across  # = e_z × direction, normalised
    rotation = np.stack([x_axis, np.cross(direction, x_axis), direction], axis=1)
    return np.round(pin.rpy.matrixToRpy(rotation), 6).tolist()


def target_rpy(scene: str) -> list[float]:
    """The 6-D goal's orientation: into the open-topped cages from above, elsewhere along the
    approach line. (Pointing down behind the crosses forces a vertical forearm through them:
    no method reached that pose.)"""
    return DOWN_RPY if scene in CAGES else approach_rpy()


def scene_document(obstacles, orientation_rpy) -> dict:
    """The JSON form of a scene (the format `mg/CageReach-v0` accepts from users)."""
    return {
        "obstacles": [{"center": np.round(c, 5).tolist(), "radius": r} for c, r in obstacles],
        "target": {"position": TARGET.tolist(), "orientation_rpy": list(orientation_rpy)},
    }


def scene_json(document: dict) -> str:
    """The document as JSON text with one obstacle per line."""
    obstacles = ",\n".join("  " + json.dumps(o) for o in document["obstacles"])
    return f'{{\n "obstacles": [\n{obstacles}\n ],\n "target": {json.dumps(document["target"])}\n}}\n'


def write(directory: Path = SCENE_DIR) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name, obstacles in scenes().items():
        (directory / f"{name}.json").write_text(scene_json(scene_document(obstacles, target_rpy(name))))


if __name__ == "__main__":
    write()
