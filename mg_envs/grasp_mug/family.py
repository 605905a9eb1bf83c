"""A seeded family of procedural mugs (`mg_envs.grasp_mug.mug.MugShape`) with a fixed split
into training and held-out mugs.

Every dimension is drawn uniformly from `RANGES` (metres, radians, kilograms), the handle's
style from both styles, its span within the wall's height. The parallel-jaw gripper opens 8 cm
between its pads: a mug's body is at most 7.6 cm across, so it can be held around the body as
well as by the rim and the handle. Mug i of a family is held out when i % 5 == 4 (20 %), so
the split does not depend on how many mugs a user asks for beyond the first ones.
"""

from __future__ import annotations

import numpy as np

from mg_envs.grasp_mug.mug import HANDLE_STYLES, MugShape

RANGES = {
    "radius": (0.03, 0.038),
    "height": (0.07, 0.11),
    "wall_thickness": (0.003, 0.007),
    "base_thickness": (0.005, 0.01),
    "handle_reach": (0.02, 0.035),
    "handle_thickness": (0.004, 0.007),
    "handle_azimuth": (0.0, 2 * np.pi),
    "mass": (0.15, 0.3),
}
HANDLE_SPAN = (0.45, 0.7)  # the handle's height span as a share of the mug's height
HELD_OUT_EVERY = 5


def random_mug(rng: np.random.Generator) -> MugShape:
    """One mug drawn from the family (module docstring)."""
    values = {name: float(rng.uniform(*bounds)) for name, bounds in RANGES.items()}
    height, thickness = values["height"], values["handle_thickness"]
    room = height - values["base_thickness"] - 2 * thickness - 0.006  # the wall's height left for the span
    span = min(rng.uniform(*HANDLE_SPAN) * height, room)
    middle = rng.uniform(values["base_thickness"] + thickness + span / 2, height - thickness - span / 2 - 0.005)
    return MugShape(
        **values,
        handle_style=HANDLE_STYLES[int(rng.integers(len(HANDLE_STYLES)))],
        handle_bottom=float(middle - span / 2),
        handle_top=float(middle + span / 2),
    )


def mug_family(count: int, seed: int = 0) -> list[MugShape]:
    """`count` mugs, mug i drawn from its own stream of `seed` (a longer family extends a shorter one)."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    streams = np.random.SeedSequence(seed).spawn(count)
    return [random_mug(np.random.default_rng(stream)) for stream in streams]


def is_held_out(index: int) -> bool:
    return index % HELD_OUT_EVERY == HELD_OUT_EVERY - 1


def split(mugs: list[MugShape]) -> tuple[list[int], list[int]]:
    """(training indices, held-out indices) of a family."""
    held = [i for i in range(len(mugs)) if is_held_out(i)]
    return [i for i in range(len(mugs)) if not is_held_out(i)], held
