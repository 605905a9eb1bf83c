"""Procedural mugs made of convex pieces, each with an exact analytic signed distance.

A mug (`MugShape`) in its own frame (z up, the base's bottom at z = 0, the body's axis the z
axis, the handle at azimuth `handle_azimuth` from +x):

- **base**: a solid cylinder of radius `radius` and height `base_thickness`;
- **wall**: `WALL_SEGMENTS` boxes whose outer faces form a regular polygon of apothem `radius`
  (outer corners meeting, inner ones overlapping), `wall_thickness` thick, from the base's top
  to `height`;
- **handle**: capsules of radius `handle_thickness` along a path in the plane of the handle's
  azimuth that leaves the wall at `handle_bottom` and rejoins it at `handle_top`, reaching
  `handle_reach` beyond the wall: a half-circle-like arc of `HANDLE_ARC_CAPSULES` chords
  (`handle_style` "round") or three straight pieces (top, outer side, bottom: "square"). Both
  ends lie on the wall's outer face, so the capsules' end caps sink into the wall.

Convex pieces keep MuJoCo's collisions faithful (each is a primitive: box, cylinder, capsule;
a single mesh of a mug would collide as its convex hull, which fills the cup). The mug's signed
distance is the minimum of the pieces' exact ones (`MugShape.sdf`): exact outside the mug and on
its surface, a lower bound of the depth inside it where pieces overlap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

WALL_SEGMENTS = 24
HANDLE_ARC_CAPSULES = 6
HANDLE_STYLES = ("round", "square")


@dataclass(frozen=True)
class Box:
    center: np.ndarray  # (3,)
    rotation: np.ndarray  # (3, 3) box axes as columns
    half: np.ndarray  # (3,)

    def sdf(self, points: np.ndarray) -> np.ndarray:
        q = np.abs((points - self.center) @ self.rotation) - self.half
        return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(-1), 0.0)


@dataclass(frozen=True)
class Cylinder:
    """Axis along z through `center`."""

    center: np.ndarray
    radius: float
    half_height: float

    def sdf(self, points: np.ndarray) -> np.ndarray:
        local = points - self.center
        d = np.stack(
            [np.linalg.norm(local[..., :2], axis=-1) - self.radius, np.abs(local[..., 2]) - self.half_height], -1
        )
        return np.linalg.norm(np.maximum(d, 0.0), axis=-1) + np.minimum(d.max(-1), 0.0)


@dataclass(frozen=True)
class Capsule:
    start: np.ndarray
    end: np.ndarray
    radius: float

    def sdf(self, points: np.ndarray) -> np.ndarray:
        axis = self.end - self.start
        t = np.clip(((points - self.start) @ axis) / (axis @ axis), 0.0, 1.0)
        closest = self.start + t[..., None] * axis
        return np.linalg.norm(points - closest, axis=-1) - self.radius


Piece = Box | Cylinder | Capsule


@dataclass(frozen=True)
class MugShape:
    """One mug's dimensions (metres, radians); module docstring."""

    radius: float = 0.04
    height: float = 0.09
    wall_thickness: float = 0.005
    base_thickness: float = 0.008
    handle_style: str = "round"
    handle_reach: float = 0.03
    handle_bottom: float = 0.025
    handle_top: float = 0.075
    handle_thickness: float = 0.006
    handle_azimuth: float = 0.0
    mass: float = 0.25

    def __post_init__(self):
        if self.handle_style not in HANDLE_STYLES:
            raise ValueError(f"handle_style must be one of {HANDLE_STYLES}, got {self.handle_style!r}")
        if not 0 < self.wall_thickness < self.radius:
            raise ValueError(f"need 0 < wall_thickness < radius, got {self.wall_thickness}, {self.radius}")
        if not 0 < self.base_thickness < self.height:
            raise ValueError(f"need 0 < base_thickness < height, got {self.base_thickness}, {self.height}")
        if not (self.handle_thickness < self.handle_bottom < self.handle_top < self.height - self.handle_thickness):
            raise ValueError(
                "the handle must lie within the wall's height: need handle_thickness < handle_bottom < "
                f"handle_top < height - handle_thickness, got {self.handle_bottom}, {self.handle_top}, {self.height}"
            )
        if not (self.handle_reach > 2 * self.handle_thickness and self.mass > 0):
            raise ValueError("need handle_reach > 2 handle_thickness (a hole to hold) and mass > 0")

    # --- pieces -----------------------------------------------------------------------------
    def base(self) -> Cylinder:
        half = self.base_thickness / 2
        return Cylinder(np.array([0.0, 0.0, half]), self.radius, half)

    def wall(self) -> list[Box]:
        half_height = (self.height - self.base_thickness) / 2
        half = np.array([self.wall_thickness / 2, self.radius * math.tan(math.pi / WALL_SEGMENTS), half_height])
        boxes = []
        for k in range(WALL_SEGMENTS):
            angle = 2 * math.pi * k / WALL_SEGMENTS
            c, s = math.cos(angle), math.sin(angle)
            rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            middle = self.radius - self.wall_thickness / 2
            boxes.append(Box(np.array([middle * c, middle * s, self.base_thickness + half_height]), rotation, half))
        return boxes

    def handle_path(self) -> np.ndarray:
        """(P, 3) the handle's axis as a polyline, in the mug frame."""
        inner = self.radius  # the wall's outer face (its apothem)
        span = (self.handle_top - self.handle_bottom) / 2
        middle = (self.handle_top + self.handle_bottom) / 2
        if self.handle_style == "round":  # half an ellipse from the bottom end out to the reach and back
            angles = np.linspace(-math.pi / 2, math.pi / 2, HANDLE_ARC_CAPSULES + 1)
            radial = inner + (self.radius + self.handle_reach - inner) * np.cos(angles)
            heights = middle + span * np.sin(angles)
        else:
            outer = self.radius + self.handle_reach
            radial = np.array([inner, outer, outer, inner])
            heights = np.array([self.handle_bottom, self.handle_bottom, self.handle_top, self.handle_top])
        c, s = math.cos(self.handle_azimuth), math.sin(self.handle_azimuth)
        return np.stack([radial * c, radial * s, heights], axis=-1)

    def handle(self) -> list[Capsule]:
        path = self.handle_path()
        return [Capsule(a, b, self.handle_thickness) for a, b in zip(path[:-1], path[1:])]

    def pieces(self) -> list[Piece]:
        return [self.base(), *self.wall(), *self.handle()]

    # --- distances --------------------------------------------------------------------------
    def sdf(self, points: np.ndarray) -> np.ndarray:
        """Signed distance (m) of (..., 3) points in the mug frame: negative inside the mug."""
        points = np.asarray(points, dtype=float)
        return np.min([piece.sdf(points) for piece in self.pieces()], axis=0)

    def bounding_radius(self) -> float:
        """A radius around (0, 0, height / 2) that holds the whole mug."""
        reach = self.radius + self.handle_reach + self.handle_thickness
        return math.hypot(reach, self.height / 2)

    # --- MuJoCo -----------------------------------------------------------------------------
    def add_geoms(self, body: mujoco.MjsBody, prefix: str = "mug", rgba=(0.85, 0.85, 0.8, 1.0)) -> list[str]:
        """Add the pieces to `body` as MuJoCo geoms named `prefix`_<piece><k>; returns the names.
        The body's mass is `mass`, spread over the pieces by volume (geoms' density)."""
        names = []
        pieces = self.pieces()
        volume = sum(_volume(piece) for piece in pieces)
        density = self.mass / volume  # overlaps counted twice: within a few percent
        for index, piece in enumerate(pieces):
            name = f"{prefix}_{type(piece).__name__.lower()}{index}"
            names.append(name)
            common = dict(name=name, rgba=list(rgba), density=density)
            if isinstance(piece, Box):
                quat = np.zeros(4)
                mujoco.mju_mat2Quat(quat, piece.rotation.ravel())
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(piece.half), pos=list(piece.center),
                              quat=list(quat), **common)  # fmt: skip
            elif isinstance(piece, Cylinder):
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[piece.radius, piece.half_height, 0.0],
                              pos=list(piece.center), **common)  # fmt: skip
            else:
                body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[piece.radius, 0.0, 0.0],
                              fromto=[*piece.start, *piece.end], **common)  # fmt: skip
        return names


def _volume(piece: Piece) -> float:
    if isinstance(piece, Box):
        return float(8 * np.prod(piece.half))
    if isinstance(piece, Cylinder):
        return math.pi * piece.radius**2 * 2 * piece.half_height
    length = float(np.linalg.norm(piece.end - piece.start))
    return math.pi * piece.radius**2 * length + 4 / 3 * math.pi * piece.radius**3
