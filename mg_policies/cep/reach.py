"""CEP for reaching through obstacles (thesis Sec. 4.5.2): the energies of App. A.4.1 over the
end effector, every body sphere x obstacle sphere pair and the joints, maximised by the
sampling optimiser of Alg. 6 at every control step.

Per step, the leaves' experts are built once in numpy (`leaves`); the particles are then
scored by `ComposedEnergy`, one matrix product and a few element-wise ops: in numpy on the
CPU, on the policy's torch device otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch

from mg_policies.arm.reach import ReachController, ReachPolicy, ReachProblem, reach_problem
from mg_policies.arm.task_maps import arm_state, obstacle_pairs, orientation_error, pair_projection, sphere_reach
from mg_policies.cep import compiled, leaves
from mg_policies.cep.compiled import CompiledStep, stacked_inputs
from mg_policies.cep.composition import ComposedEnergy
from mg_policies.common.sampling import OptimiserConfig, optimise


@dataclass(frozen=True)
class ReachEnergies:
    """Parameters of the reaching energies (cf. thesis Table A.2).

    horizon: the dt of the one-step transition every leaf scores (Eq. A.28), in seconds;
        longer than the control period so that the hard obstacle and joint-limit energies
        look far enough ahead for the arm to brake within its acceleration limits.
    target_metric, target_alpha: Lambda (a multiple of I) and the truncation radius (m) of
        the target-position leaf. 0.3 m rather than 0.15 m: the stronger pull carries the arm
        past more of the cages' local minima (50 episodes, seed 0: cage_1 47 -> 49 of 50,
        cage_2 27 -> 33, 6-D cage_2 22 -> 32, 6-D three_obstacles 36 -> 46) but fewer through
        the cross (46 -> 35).
    orientation_metric, orientation_alpha: the same for the orientation leaf (rad).
    velocity_metric: Lambda (a multiple of I) of the joint-velocity leaf.
    obstacle_margin: surface clearance (m) on top of r_obstacle + r_body.
    """

    horizon: float = 0.1
    target_metric: float = 1.0
    target_alpha: float = 0.3
    orientation_metric: float = 0.1
    orientation_alpha: float = 0.3
    velocity_metric: float = 0.0005
    obstacle_margin: float = 0.01


class CEPReachController(ReachController):
    """Joint accelerations for an arm that reaches a target while avoiding spheres.

    Args:
        problem: the task (`ReachProblem`).
        energies, optimiser: parameters (ReachEnergies, OptimiserConfig; defaults if None).
        device, dtype: where and in what precision the particles are scored (default dtype:
            float64 on the CPU, float32 elsewhere). On the CPU in float64 a step runs compiled
            (`mg_policies.cep.compiled`), or, with `reference=True`, in numpy, the reference
            it is tested against; both draw the same particles (from the same torch
            generator) and are far cheaper than torch for a control step's few tens of
            particles. Elsewhere the particles are scored in torch.
        seed: seed of the optimiser's torch.Generator.
        reference: run the numpy path instead of the compiled one (CPU, float64).
    """

    def __init__(
        self,
        problem: ReachProblem,
        energies: ReachEnergies | None = None,
        optimiser: OptimiserConfig | None = None,
        device: str | torch.device = "cpu",
        dtype: torch.dtype | None = None,
        seed: int = 0,
        reference: bool = False,
    ):
        super().__init__(problem)
        self.energies, self.optimiser = energies or ReachEnergies(), optimiser or OptimiserConfig()
        self.device = torch.device(device)
        # float64 on the CPU shares memory with the numpy leaves; float32 on accelerators
        self.dtype = dtype or (torch.float64 if self.device.type == "cpu" else torch.float32)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self._in_numpy = self.device.type == "cpu" and self.dtype == torch.float64
        self._compiled = CompiledReachStep(self) if self._in_numpy and not reference else None

    def leaves(self, q: np.ndarray, qdot: np.ndarray) -> tuple[list[leaves.QuadraticLeaf], list[leaves.BoundLeaf]]:
        """Every leaf's expert at (q, qdot) (Alg. 6, first loop), numpy on the CPU."""
        e, dt = self.energies, self.energies.horizon
        state = arm_state(self.robot, q, qdot)
        jacobian = state.ee_jacobian
        quadratic = [
            leaves.target_position(
                state.ee_position,
                state.ee_velocity,
                jacobian[:3],
                self.target_position,
                e.target_metric,
                dt,
                e.target_alpha,
            ),
            leaves.joint_velocity(qdot, e.velocity_metric, dt),
        ]
        if self.target_rotation is not None:
            theta, theta_dot, to_theta = orientation_error(state, self.target_rotation)
            quadratic.append(
                leaves.target_orientation(
                    theta, theta_dot, to_theta @ jacobian[3:], e.orientation_metric, dt, e.orientation_alpha
                )
            )
        pairs = obstacle_pairs(
            state, self.robot.spheres.radii, self.obstacle_centers, self.obstacle_radii, e.obstacle_margin
        )
        # a pair whose bound no admissible acceleration can break cannot matter to any particle
        bound = leaves.obstacle_acceleration_bound(pairs.distance, pairs.rate, pairs.alpha, dt)
        sphere, obstacle = np.nonzero(bound > -sphere_reach(state, self.max_acceleration)[:, None])
        bounds = [
            leaves.obstacle_avoidance(
                pairs.distance[sphere, obstacle],
                pairs.rate[sphere, obstacle],
                pairs.alpha[sphere, obstacle],
                pair_projection(state, pairs, sphere, obstacle),
                dt,
            ),
            leaves.joint_limits(q, qdot, self.robot.q_lower, self.robot.q_upper, dt),
        ]
        return quadratic, bounds

    def joint_acceleration(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The CEP action (rad/s^2) at configuration state (q, qdot)."""
        q, qdot = np.asarray(q, dtype=float), np.asarray(qdot, dtype=float)
        if self._compiled is not None:
            return self._compiled(q, qdot)
        device = None if self._in_numpy else self.device
        energy = ComposedEnergy(*self.leaves(q, qdot), device=device, dtype=self.dtype)
        box = np.stack(self.acceleration_box(qdot))
        if not self._in_numpy:
            box = torch.as_tensor(box, dtype=self.dtype).to(self.device)
        best, _ = optimise(energy.score, box[0], box[1], self.optimiser, self.generator)
        return best if self._in_numpy else best.cpu().double().numpy()


class CompiledReachStep:
    """A `CEPReachController`'s step by `compiled.reach_step`, with the controller's scene,
    target, energies and optimiser as they are at each call."""

    def __init__(self, controller: CEPReachController):
        self.controller = controller
        self.step = CompiledStep(controller.robot)

    def energies(self) -> np.ndarray:
        e = self.controller.energies
        return np.array([e.horizon, e.target_metric, e.target_alpha, e.orientation_metric, e.orientation_alpha,
                         e.velocity_metric, e.obstacle_margin])  # fmt: skip

    def scene_arrays(self) -> tuple:
        """The kernel's arguments after the chain's, up to the target position."""
        c = self.controller
        return c.robot.spheres.radii, c.obstacle_centers, c.obstacle_radii

    def rotation_arrays(self) -> tuple:
        rotation = self.controller.target_rotation
        return rotation is not None, np.eye(3) if rotation is None else rotation

    def __call__(self, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        c = self.controller
        noise, config = self.step.optimiser_inputs(c.optimiser, c.generator)
        compiled.reach_step(
            q, qdot, noise, config, self.step.chain_arrays, *self.scene_arrays(), c.target_position,
            *self.rotation_arrays(), self.energies(), c.max_acceleration, c.robot.velocity_limits, c.control_dt,
            c.robot.q_lower, c.robot.q_upper, self.step.best,
        )  # fmt: skip
        return self.step.best.copy()


def joint_accelerations(controllers: list[CEPReachController], qs: np.ndarray, qdots: np.ndarray) -> np.ndarray:
    """`joint_acceleration` of each controller at its row of qs and qdots (N, n), in one
    compiled call when they share a robot, a scene, a target rotation, a control period and an
    optimiser (one by one otherwise); each draws its own noise, so the rows are what each would
    return alone."""
    first = controllers[0]

    def same(c: CEPReachController) -> bool:
        rotations = (c.target_rotation, first.target_rotation)
        return (
            c._compiled is not None and c.robot.name == first.robot.name and c.optimiser == first.optimiser
            and c.control_dt == first.control_dt and np.array_equal(c.obstacle_centers, first.obstacle_centers)
            and np.array_equal(c.obstacle_radii, first.obstacle_radii)
            and (rotations[0] is None) == (rotations[1] is None)
            and (rotations[0] is None or np.array_equal(*rotations))
        )  # fmt: skip

    if not all(same(c) for c in controllers):
        return np.array([c.joint_acceleration(q, qdot) for c, q, qdot in zip(controllers, qs, qdots)])
    steps = [c._compiled for c in controllers]
    noises, config = stacked_inputs([step.step for step in steps], controllers)
    bests = np.empty_like(qs)
    compiled.reach_steps(
        qs, qdots, noises, config, steps[0].step.chain_arrays, *steps[0].scene_arrays(),
        np.array([c.target_position for c in controllers]), *steps[0].rotation_arrays(),
        np.array([step.energies() for step in steps]), np.array([c.max_acceleration for c in controllers]),
        first.robot.velocity_limits, first.control_dt, first.robot.q_lower, first.robot.q_upper, bests,
    )  # fmt: skip
    return bests


def cep_policy(env: gym.Env, seed: int, device: str = "cpu", energies: dict | None = None, **optimiser) -> ReachPolicy:
    """CEP as a policy of a CageReach env, with `OptimiserConfig(**optimiser)` (particles,
    steps, method, ...) and `ReachEnergies(**energies)`; `seed` seeds its sampler (the
    runner's factory signature, `training.runner`)."""
    problem = reach_problem(env)
    controller = CEPReachController(
        problem,
        energies=ReachEnergies(**(energies or {})),
        optimiser=OptimiserConfig(**optimiser),
        device=device,
        seed=seed,
    )
    return ReachPolicy(controller, problem.max_acceleration)
