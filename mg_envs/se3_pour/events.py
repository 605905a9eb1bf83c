"""What happens to the pouring task during an episode: pushes on the arm and a moving pot.

Both are drawn at reset from the env's seeded generator, so an episode replays exactly.

- `ForcePulses` (the `disturbance` scenario; the thesis pushed and held the real arm): pulses
  of `PULSE_FORCE` newtons on one of the links 3-7 at its centre of mass, in a direction drawn
  uniformly on the sphere, each lasting `PULSE_DURATION`; the first starts within the first 2 s,
  the next ones 1-2.5 s after the previous one ended, none after `PULSE_WINDOW`. The arm's
  computed torque does not know these forces: they push the arm off its path until its velocity
  control pulls it back, and the field has to recover from where it ends up.
- `PotMotion` (the `moving_target` scenario): the pot slides over the table once, starting
  between 1 and 3 s, in `MOVE_DURATION` with a smooth (quintic) profile, to a place drawn
  `MOVE_DISTANCE` away inside `POT_REGION`, where the pouring pose stays reachable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PULSE_FORCE = 250.0  # N
PULSE_DURATION = 0.3  # s
PULSE_WINDOW = 8.0  # s: no pulse starts later
PULSE_LINKS = ("link3", "link4", "link5", "link6", "link7")
MOVE_START = (1.0, 3.0)  # s
MOVE_DURATION = 1.5  # s
MOVE_DISTANCE = (0.10, 0.20)  # m
POT_REGION = ((0.5, 0.75), (-0.55, -0.2))  # m: x and y of the pot's centre


@dataclass(frozen=True)
class Pulse:
    start: float
    link: str
    force: np.ndarray  # (3,) N, world axes


class ForcePulses:
    """The pulses of one episode (module docstring)."""

    def __init__(self, rng: np.random.Generator):
        pulses, time = [], rng.uniform(0.0, 2.0)
        while time < PULSE_WINDOW:
            direction = rng.normal(size=3)
            link = PULSE_LINKS[rng.integers(len(PULSE_LINKS))]
            pulses.append(Pulse(float(time), link, PULSE_FORCE * direction / np.linalg.norm(direction)))
            time += PULSE_DURATION + rng.uniform(1.0, 2.5)
        self.pulses = tuple(pulses)

    def active(self, time: float) -> Pulse | None:
        """The pulse acting at `time`, if any."""
        for pulse in self.pulses:
            if pulse.start <= time < pulse.start + PULSE_DURATION:
                return pulse
        return None


def smooth_step(s: float) -> float:
    """The quintic 10 s³ - 15 s⁴ + 6 s⁵ on [0, 1], clipped: zero velocity and acceleration at both ends."""
    s = min(1.0, max(0.0, s))
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class PotMotion:
    """The pot's one slide of an episode (module docstring), from `start` (its bottom centre)."""

    def __init__(self, rng: np.random.Generator, start: np.ndarray):
        self.origin = np.asarray(start, dtype=float).copy()
        self.start_time = float(rng.uniform(*MOVE_START))
        while True:
            angle, distance = rng.uniform(-math.pi, math.pi), rng.uniform(*MOVE_DISTANCE)
            target = self.origin + distance * np.array([math.cos(angle), math.sin(angle), 0.0])
            if all(low <= value <= high for value, (low, high) in zip(target[:2], POT_REGION)):
                break
        self.target = target

    def position(self, time: float) -> np.ndarray:
        """The pot's bottom centre at `time`."""
        s = smooth_step((time - self.start_time) / MOVE_DURATION)
        return self.origin + s * (self.target - self.origin)
