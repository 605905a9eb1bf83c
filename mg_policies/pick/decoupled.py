"""The decoupled baseline of thesis Fig. 5.5: grasps first, then a trajectory to one of them.

1. sample `grasps` palm poses from SE(3)-DiF for the mug (`mg_policies.grasp.sampling`);
2. solve each one's inverse kinematics from the start (`mg_envs.robots.Robot.inverse_kinematics`,
   the tool centre point to the grasp's) and keep the solutions that reach it within
   `IK_TOLERANCE` with the arm's spheres clear of the obstacles and the table
   (`mg_envs.pick_clutter.scene.spheres_clear`);
3. CHOMP (Ratliff et al. 2009) from the straight line in joint space to each of the `candidates`
   kept grasps of lowest energy: the waypoints before the fixed goal descend the trajectory cost
   of `mg_policies.pick.costs` without its grasp terms along the covariant gradient
   (AᵀA)⁻¹ ∇J, A the prior's acceleration matrix, each step scaled to move no joint more than
   a bound that falls geometrically from `max_step` to `min_step` rad; each goal keeps the
   trajectory of lowest cost it reached, and the plan is the lowest of those.

With no reachable grasp the plan is CHOMP's to the unreachable grasp of lowest energy's IK
result (the arm goes as near as it can).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import torch

from mg_envs.pick_clutter.scene import reachable_configurations
from mg_policies.pick.costs import PickCosts
from mg_policies.pick.prior import acceleration_matrix

IK_TOLERANCE = 1e-3
IK_CLEARANCE = 0.005  # m between the grasp configuration's spheres and the obstacles or the table


@dataclass(frozen=True)
class ChompSettings:
    """CHOMP's iterations, its step bounds (rad per joint) and how many grasps it plans for."""

    iterations: int = 150
    max_step: float = 0.05
    min_step: float = 0.001
    candidates: int = 8


def reachable_grasps(robot, mug_pose: np.ndarray, palms: np.ndarray, start: np.ndarray, obstacles) -> tuple:
    """(arm configurations (K, 7), kept indices) of the palm poses (N, 4, 4, mug frame) whose IK
    from `start` (7,) reaches them clear of the obstacles and the table (module docstring)."""
    configurations, kept = reachable_configurations(
        robot, mug_pose, palms, start, obstacles, IK_TOLERANCE, IK_CLEARANCE
    )
    return np.asarray([q[:7] for q in configurations]).reshape(-1, 7), kept


def chomp(costs: PickCosts, goals: torch.Tensor, waypoints: int, settings: ChompSettings) -> tuple:
    """CHOMP towards each goal configuration (K, 7): trajectories (K, T, 7) ending at their
    goal and their costs J (K,), the grasp terms left out (module docstring)."""
    no_grasp = replace(costs.weights, grasp=0.0, reach=0.0)
    start = costs.start
    fractions = torch.arange(1, waypoints, dtype=start.dtype, device=start.device)[:, None] / waypoints
    interior = (start + fractions * (goals[:, None] - start)).detach()
    metric = acceleration_matrix(waypoints - 1, start.dtype, start.device)
    inverse_metric = torch.linalg.inv(metric.T @ metric)
    best = torch.cat([interior, goals[:, None]], dim=1)
    with torch.no_grad():
        best_cost = costs.total(best, 1.0, no_grasp)
    for k in range(settings.iterations):
        bound = settings.max_step * (settings.min_step / settings.max_step) ** (k / max(settings.iterations - 1, 1))
        with torch.enable_grad():
            interior = interior.detach().requires_grad_(True)
            (gradient,) = torch.autograd.grad(
                costs.total(torch.cat([interior, goals[:, None]], dim=1), 1.0, no_grasp).sum(), interior
            )
        step = inverse_metric @ gradient
        largest = step.abs().amax(dim=(1, 2), keepdim=True).clamp_min(1e-12)
        interior = interior.detach() - step * torch.clamp(bound / largest, max=1.0)
        trajectories = torch.cat([interior, goals[:, None]], dim=1)
        with torch.no_grad():
            cost = costs.total(trajectories, 1.0, no_grasp)
        better = cost < best_cost
        best[better], best_cost[better] = trajectories[better], cost[better]
    return best, best_cost
