"""CEP for hitting a puck (thesis Sec. 4.5.3, Eq. 4.38): energies over the arm's joint
accelerations that track the agent's desired tip velocity ψ, pull the mallet to the puck and
keep every part of the arm above the table, maximised by the sampling optimiser of Alg. 6 at
every control step; and the velocity-level CEP that guides residual control (Eq. 4.37).

The leaves are those of App. A.4.1 (`mg_policies.cep.leaves`), over the one-step transition of
horizon dt (Eq. A.28), with x the mallet tip and J its linear Jacobian:

- **velocity tracking** of ψ: −m_ψ ||ẋ' − ψ||², ẋ' = ẋ + dt J a (the joint-velocity leaf's form,
  Eqs. A.50-A.52, in the tip's space);
- **puck attractor**: the target-position leaf (Eqs. A.29-A.33) to the puck's centre raised to
  `attractor_height` above the table, −m_p ||x' − x_p||². With ψ and the attractor alone the
  tip settles at ẋ = ψ − k (x − x_p), k = m_p dt / (2 m_ψ) (`PuckEnergies.attractor_gain`);
- **table avoidance**: a hard (uniform) energy per body point, its next distance to the table
  at least radius + margin (the obstacle leaf, Eqs. A.40-A.46): for the arm's collision spheres
  the distance to the table's box (from its nearest point; above the table that is the height
  over its top and the vertical), for points along the mallet their height over the top's
  plane, wherever they are. Bounding only the height of points over the table's footprint let
  the mallet dive below the top beside the table and strike its side (a SAC run of `mg eval
  puck-rl`, r3, found it); with the box's distance SAC still touched the table in 2 of 100
  training episodes of one run. The puck lies on the top: the mallet has no reason to go lower;
- joint limits (Eqs. A.47-A.49) and a small joint-velocity damping (Eqs. A.50-A.52).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from mg_envs.core.validation import finite_number, positive_number
from mg_envs.puck_hit import scene
from mg_envs.robots import Robot
from mg_policies.arm.experts import BoundLeaf, QuadraticLeaf
from mg_policies.arm.reach import acceleration_box
from mg_policies.cep import compiled, leaves
from mg_policies.cep.compiled import CompiledStep, OptimiserInputs, stacked_inputs
from mg_policies.cep.composition import ComposedEnergy
from mg_policies.common.sampling import OptimiserConfig, optimise

# fractions of the mallet's axis, from the flange to the tip, whose spheres (the mallet's radius)
# must clear the table: 2 cm apart, so that with the margin they cover the capsule between them
# (with only the middle and the tip, the mallet's side between them struck the table's edge)
MALLET_POINTS = tuple(np.linspace(0.25, 1.0, 7))
MALLET_FRACTIONS = np.array(MALLET_POINTS)
_IDENTITY3, _ONES3 = np.eye(3), np.ones(3)  # π_g's velocity leaf: rows I, weight 1


@dataclass(frozen=True)
class PuckEnergies:
    """Parameters of the puck-hitting energies.

    horizon: dt of the one-step transition every leaf scores (s), as for reaching (0.1 s: the
        table's hard energy looks far enough ahead for the arm to brake).
    tracking_metric: m_ψ, weight of the squared tip-velocity error ((m/s)⁻²).
    attractor_metric, attractor_alpha: m_p (m⁻²) and the truncation radius (m) of the puck
        attractor; with the defaults the tip heads for the puck at 2 m/s per metre, at most
        2 x 0.15 = 0.3 m/s, when ψ = 0.
    attractor_height: the attractor's height above the table (m): the tip's centre there puts
        the mallet's cap against the puck's side, clear of the table.
    velocity_metric: weight of the joint-velocity damping.
    table_margin: clearance (m) between the table and every body point's surface.
    """

    horizon: float = 0.1
    tracking_metric: float = 0.025
    attractor_metric: float = 1.0
    attractor_alpha: float = 0.15
    attractor_height: float = 0.03
    velocity_metric: float = 0.0005
    table_margin: float = 0.005

    def __post_init__(self):
        for name in ("horizon", "tracking_metric", "attractor_metric", "attractor_alpha"):
            positive_number(name, getattr(self, name))
        for name in ("attractor_height", "velocity_metric", "table_margin"):
            finite_number(name, getattr(self, name), 0.0)

    @property
    def attractor_gain(self) -> float:
        """k (1/s) of the tip's steady velocity ψ − k (x − x_p) (module docstring)."""
        return self.attractor_metric * self.horizon / (2.0 * self.tracking_metric)


@dataclass(frozen=True)
class TipState:
    """The mallet tip and the points that must clear the table, at one (q, q̇)."""

    position: np.ndarray  # (3,)
    velocity: np.ndarray  # (3,)
    jacobian: np.ndarray  # (3, n) linear rows
    distances: np.ndarray  # (P,) of the points to the table
    distance_rates: np.ndarray  # (P,)
    distance_rows: np.ndarray  # (P, n): a -> the points' acceleration away from the table
    clearances: np.ndarray  # (P,) least distance of each point (radius + margin)


TABLE_BOX_CENTER = np.array([*scene.TABLE_CENTER, scene.TABLE_TOP / 2])
TABLE_BOX_HALF = np.array([*scene.TABLE_HALF, scene.TABLE_TOP / 2])


def table_distance(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(signed distance (P,), unit direction away from the table (P, 3)) of points (P, 3) to the
    table's box: from its nearest point outside it, along the nearest face's normal inside."""
    local = points - TABLE_BOX_CENTER
    q = np.abs(local) - TABLE_BOX_HALF
    outside = np.maximum(q, 0.0)
    norm = np.linalg.norm(outside, axis=1)
    sign = np.where(local < 0, -1.0, 1.0)
    face = np.eye(3)[np.argmax(q, axis=1)] * sign
    direction = np.where(norm[:, None] > 0, sign * outside / np.maximum(norm, 1e-12)[:, None], face)
    return norm + np.minimum(q.max(axis=1), 0.0), direction


def tip_state(robot: Robot, tip_offset: np.ndarray, q: np.ndarray, qdot: np.ndarray, margin: float) -> TipState:
    """The tip's kinematics and the table-clearance points (the arm's collision spheres and
    `MALLET_POINTS`) with their distances to the table, by pinocchio, in one pass."""
    kinematics = robot.kinematics(q)
    rotation, flange = kinematics.ee_pose[:3, :3], kinematics.ee_pose[:3, 3]
    linear, angular = kinematics.ee_jacobian[:3], kinematics.ee_jacobian[3:]
    along = rotation @ tip_offset[:3, 3]
    mallet_levers = np.array([fraction * along for fraction in MALLET_POINTS])  # (M, 3) world offsets
    # J_p = J_v − [r]× J_ω for a point at lever r from the flange
    mallet_jacobians = linear[None] - np.cross(mallet_levers[:, :, None], angular[None], axis=1)
    points = np.concatenate([kinematics.sphere_centers, flange + mallet_levers])
    jacobians = np.concatenate([kinematics.sphere_jacobians, mallet_jacobians])
    radii = np.concatenate([robot.spheres.radii, np.full(len(MALLET_POINTS), scene.MALLET_RADIUS)])
    sphere_distances, sphere_directions = table_distance(kinematics.sphere_centers)
    mallet_points = points[len(sphere_distances) :]
    distances = np.concatenate([sphere_distances, mallet_points[:, 2] - scene.TABLE_TOP])
    directions = np.concatenate([sphere_directions, np.tile([0.0, 0.0, 1.0], (len(mallet_points), 1))])
    rows = np.einsum("pi,pin->pn", directions, jacobians)
    tip_jacobian = mallet_jacobians[-1]
    return TipState(
        position=flange + mallet_levers[-1],
        velocity=tip_jacobian @ qdot,
        jacobian=tip_jacobian,
        distances=distances,
        distance_rates=rows @ qdot,
        distance_rows=rows,
        clearances=radii + margin,
    )


def attractor_point(puck: np.ndarray, height: float) -> np.ndarray:
    """The puck's centre at `height` above the table."""
    return np.array([puck[0], puck[1], scene.TABLE_TOP + height])


class PuckCEPController:
    """Joint accelerations that track a desired tip velocity ψ near the puck without touching
    the table (Eq. 4.38; module docstring).

    Args:
        robot: the arm (`mg/PuckHit-v0`'s `robot`), with collision spheres.
        tip_offset: the mallet tip's pose in the flange frame (the env's `tip_offset`).
        max_acceleration: rad/s² bound of each joint acceleration; control_dt: the env's step.
        energies, optimiser: `PuckEnergies`, `OptimiserConfig` (defaults if None).
        seed: seed of the optimiser's torch.Generator.
        reference: run a step in numpy (`leaves`), the reference of the compiled step
            (`mg_policies.cep.compiled.puck_step`, the default) that draws the same particles.
    """

    def __init__(
        self,
        robot: Robot,
        tip_offset: np.ndarray,
        max_acceleration: np.ndarray,
        control_dt: float,
        energies: PuckEnergies | None = None,
        optimiser: OptimiserConfig | None = None,
        seed: int = 0,
        reference: bool = False,
    ):
        self.robot, self.tip_offset = robot, np.asarray(tip_offset, dtype=float)
        self.max_acceleration = np.broadcast_to(np.asarray(max_acceleration, dtype=float), (robot.nv,)).copy()
        self.control_dt = float(control_dt)
        self.energies, self.optimiser = energies or PuckEnergies(), optimiser or OptimiserConfig()
        self.generator = torch.Generator().manual_seed(seed)
        self._compiled = None if reference else CompiledPuckStep(self)

    def leaves(
        self, q: np.ndarray, qdot: np.ndarray, puck: np.ndarray, psi: np.ndarray
    ) -> tuple[list[QuadraticLeaf], list[BoundLeaf]]:
        """Every leaf's expert at (q, q̇) for the puck at `puck` and the desired tip velocity ψ."""
        e, dt = self.energies, self.energies.horizon
        tip = tip_state(self.robot, self.tip_offset, q, qdot, e.table_margin)
        goal = attractor_point(puck, e.attractor_height)
        quadratic = [
            QuadraticLeaf(tip.jacobian, (np.asarray(psi, dtype=float) - tip.velocity) / dt, e.tracking_metric * dt**2),
            leaves.target_position(
                tip.position, tip.velocity, tip.jacobian, goal, e.attractor_metric, dt, e.attractor_alpha
            ),
            leaves.joint_velocity(qdot, e.velocity_metric, dt),
        ]
        bounds = [
            leaves.obstacle_avoidance(tip.distances, tip.distance_rates, tip.clearances, tip.distance_rows, dt),
            leaves.joint_limits(q, qdot, self.robot.q_lower, self.robot.q_upper, dt),
        ]
        return quadratic, bounds

    def joint_acceleration(self, q: np.ndarray, qdot: np.ndarray, puck: np.ndarray, psi: np.ndarray) -> np.ndarray:
        """The CEP action (rad/s²) at (q, q̇), the puck at `puck`, for the desired tip velocity ψ."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        if self._compiled is not None:
            return self._compiled(q, qdot, puck, psi)
        energy = ComposedEnergy(*self.leaves(q, qdot, puck, psi), device=None)
        box = acceleration_box(self.robot, self.max_acceleration, qdot, self.control_dt)
        best, _ = optimise(energy.score, *box, self.optimiser, self.generator)
        return best


class CompiledPuckStep:
    """A `PuckCEPController`'s step by `compiled.puck_step`, with the controller's energies and
    optimiser as they are at each call."""

    def __init__(self, controller: PuckCEPController):
        self.controller = controller
        self.step = CompiledStep(controller.robot)

    def energies(self) -> np.ndarray:
        e = self.controller.energies
        return np.array(
            [e.horizon, e.tracking_metric, e.attractor_metric, e.attractor_alpha, e.velocity_metric, e.table_margin]
        )

    def scene_arrays(self) -> tuple:
        """The kernel's arguments after the chain's, up to the attractor."""
        c = self.controller
        return (c.robot.spheres.radii, c.tip_offset, MALLET_FRACTIONS, scene.MALLET_RADIUS, TABLE_BOX_CENTER,
                TABLE_BOX_HALF, scene.TABLE_TOP)  # fmt: skip

    def __call__(self, q: np.ndarray, qdot: np.ndarray, puck: np.ndarray, psi: np.ndarray) -> np.ndarray:
        c = self.controller
        noise, config = self.step.optimiser_inputs(c.optimiser, c.generator)
        compiled.puck_step(
            q, qdot, noise, config, self.step.chain_arrays, *self.scene_arrays(),
            attractor_point(puck, c.energies.attractor_height), np.asarray(psi, dtype=float), self.energies(),
            c.max_acceleration, c.robot.velocity_limits, c.control_dt, c.robot.q_lower, c.robot.q_upper,
            self.step.best,
        )  # fmt: skip
        return self.step.best.copy()


def joint_accelerations(
    controllers: list[PuckCEPController], qs: np.ndarray, qdots: np.ndarray, pucks: np.ndarray, psis: np.ndarray
) -> np.ndarray:
    """`joint_acceleration` of each controller at its row of qs, qdots, pucks and ψs (N, ·), in
    one compiled call when they share a robot, a tool, a control period and an optimiser (one
    by one otherwise); each draws its own noise, so the rows are what each would return alone."""
    first = controllers[0]
    batchable = all(
        c._compiled is not None and c.robot.name == first.robot.name and c.optimiser == first.optimiser
        and c.control_dt == first.control_dt and np.array_equal(c.tip_offset, first.tip_offset)
        for c in controllers
    )  # fmt: skip
    if not batchable:
        return np.array([c.joint_acceleration(*state) for c, *state in zip(controllers, qs, qdots, pucks, psis)])
    steps = [c._compiled for c in controllers]
    noises, config = stacked_inputs([step.step for step in steps], controllers)
    attractors = np.array([attractor_point(puck, c.energies.attractor_height) for c, puck in zip(controllers, pucks)])
    bests = np.empty_like(qs)
    compiled.puck_steps(
        qs, qdots, noises, config, steps[0].step.chain_arrays, *steps[0].scene_arrays(), attractors,
        np.asarray(psis, dtype=float), np.array([step.energies() for step in steps]),
        np.array([c.max_acceleration for c in controllers]), first.robot.velocity_limits, first.control_dt,
        first.robot.q_lower, first.robot.q_upper, bests,
    )  # fmt: skip
    return bests


class GuidingVelocityCEP:
    """The guiding policy π_g of residual control (Eq. 4.37): a CEP over the tip's velocity v
    with the puck attractor, −||v − k (x̂_p − x)||² (x̂_p the attractor point truncated to the
    α-ball around x, Eq. A.33, k `PuckEnergies.attractor_gain`), and the table's hard energy on
    the mallet tip, its next distance to the table d + dt u·v at least its clearance (u the
    direction away from the table); v within ±`max_speed`.

    Residual control adds the agent's ψ to this v: the table energy shapes only π_g's share of
    the motion, which is the baseline's point.

    Its optimisation runs compiled (`compiled.optimise`), or in numpy with `reference=True`, the
    reference it is tested against; both draw the same particles.
    """

    def __init__(
        self,
        max_speed: float,
        energies: PuckEnergies | None = None,
        optimiser: OptimiserConfig | None = None,
        seed: int = 0,
        reference: bool = False,
    ):
        self.max_speed = float(max_speed)
        self.energies, self.optimiser = energies or PuckEnergies(), optimiser or OptimiserConfig(steps=3)
        self.generator = torch.Generator().manual_seed(seed)
        self._compiled_inputs = None if reference else OptimiserInputs(3)

    def velocity(self, tip: np.ndarray, puck: np.ndarray) -> np.ndarray:
        """π_g's tip velocity (m/s) for the tip at `tip` and the puck at `puck`."""
        e = self.energies
        goal = leaves.truncated_target(tip, attractor_point(puck, e.attractor_height), e.attractor_alpha)
        distance, direction = table_distance(np.asarray(tip, dtype=float)[None])
        lower = (scene.MALLET_RADIUS + e.table_margin - distance) / e.horizon
        attraction = e.attractor_gain * (goal - tip)
        bound = np.full(3, self.max_speed)
        if self._compiled_inputs is not None:
            noise, config = self._compiled_inputs(self.optimiser, self.generator)
            best = np.empty(3)
            compiled.optimise(_IDENTITY3, attraction, _ONES3, 3, direction, lower, 1, -bound, bound, noise, config,
                              best)  # fmt: skip
            return best
        energy = ComposedEnergy(
            [QuadraticLeaf(np.eye(3), attraction, 1.0)],
            [BoundLeaf(direction, lower, np.array([np.inf]))],
            device=None,
        )
        best, _ = optimise(energy.score, -bound, bound, self.optimiser, self.generator)
        return best
