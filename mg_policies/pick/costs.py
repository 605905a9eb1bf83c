"""The cost J(τ, k) = Σ_j ω_j c_j(τ, k) of a picking trajectory (thesis Sec. 5.4), for batches
of trajectories τ (P, T, 7) in torch, differentiable.

With FK the batched kinematics of the arm with its gripper (`mg_policies.arm.batched_kinematics`),
H_w^o the mug's pose and q_0 the start:

- `grasp`: c(q_T, k) = E(H_w^o⁻¹ FK_palm(q_T), k), a grasp energy of the palm's pose in the mug's
  frame at noise phase k: SE(3)-DiF's (`dif_grasp_energy`) or 1 − p or −log p of the grasp
  classifier's p(success) (`classifier_grasp_energy`);
- `reach`: relu(‖p_tcp(q_T) − c‖ − r)² / REACH_SCALE², the tool centre point at q_T within the
  mug's bounding sphere (centre c, radius r): the grasp energy is trained on grasps and their
  noisy copies within ~10 cm, and farther out its values mean nothing (its minima there lay
  30 cm over the mug);
- `collision`: Σ relu(margin − d)² / margin² over the robot's collision spheres against the
  obstacle spheres, d the gap between surfaces, at the waypoints and halfway between
  consecutive ones (q_0 included), and for the hand (the spheres from the arm's sixth joint on)
  also at q_T raised by the env's `LIFT`, where the lift takes it;
- `table`: the same against the table (z = 0) for the spheres over it
  (`mg_envs.pick_clutter.scene.over_table`);
- `mug`: the same against the mug's bounding sphere before the final approach (every checked
  configuration but the last two waypoints and the point between them): the arm keeps off
  the mug until it grasps it;
- `approach`: the palm at q_{T−1} stands `APPROACH` m back along its approach axis from the
  palm at q_T, the same rotation (‖Δp‖² / APPROACH² + ‖ΔR‖²_F / 2), so the last segment moves
  the open jaw onto the grasp instead of sweeping it through the mug;
- `speed`: Σ relu(|q_t − q_{t−1}| − `SPEED_SHARE` v_max h)² / LIMIT_MARGIN² over the segments,
  h = `MOVE_S` / T the env's time per segment: a trajectory the servo can follow within the
  joints' velocity limits (its cubic's speed peaks above the segment's mean);
- `smoothness`: ½ ‖A (τ − μ)‖², the smooth prior's energy (`mg_policies.pick.prior`);
- `limits`: Σ relu(distance past the joint range shrunk by `LIMIT_MARGIN`)² / LIMIT_MARGIN²;
- `preference`: 1 − ⟨z, d⟩, z the palm's approach axis at q_T and d a preferred approach
  direction (unit, the mug's frame), where one is given (`GraspCost`'s grasp-region choice).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import torch
import torch.nn.functional as F

from mg_envs.core.scene import Obstacle
from mg_envs.grasp_mug.grasp_check import TCP_OFFSET
from mg_envs.pick_clutter.env import LIFT, MOVE_S
from mg_envs.pick_clutter.scene import over_table
from mg_policies.arm.batched_kinematics import BatchedKinematics
from mg_policies.pick.prior import acceleration_cost

GraspEnergy = Callable[[torch.Tensor, float], torch.Tensor]  # (P, 4, 4) palm poses in the mug frame, phase -> (P,)
APPROACH = 0.06  # m
LIMIT_MARGIN = 0.05  # rad
PALM_FRAME = "flange"  # the grasp models' palm frame: the gripper's base at the arm's flange
REACH_SCALE = 0.05  # m
SPEED_SHARE = 0.6  # of each joint's velocity limit, for a segment's mean speed
HAND_FROM_JOINT = 6  # pinocchio joint id from which the spheres rise with the lift


@dataclass(frozen=True)
class CostWeights:
    """ω_j of each cost (module docstring); `margin` (m) is the clearance aimed at."""

    grasp: float = 1.0
    reach: float = 30.0
    collision: float = 30.0
    table: float = 30.0
    mug: float = 30.0
    approach: float = 3.0
    smoothness: float = 3.0
    limits: float = 30.0
    speed: float = 30.0
    preference: float = 0.0
    margin: float = 0.02


def dif_grasp_energy(model, code: torch.Tensor) -> GraspEnergy:
    """SE(3)-DiF's E_θ(H, z, k) for the mug of shape code `code` (float64 in and out)."""
    dtype = next(model.parameters()).dtype
    code = code.detach().to(dtype)

    def energy(H: torch.Tensor, phase: float) -> torch.Tensor:
        return model.energy(H.to(dtype), code, phase).to(H.dtype)

    return energy


CLASSIFIER_COSTS = ("probability", "log")


def classifier_grasp_energy(classifier, code: torch.Tensor, form: str = "probability") -> GraspEnergy:
    """A grasp cost from p = p(success | H, z) of a `mg_policies.grasp.baselines.GraspClassifier`
    (any phase): `probability`, 1 − p, the classifier's output as the field (thesis Sec. 5.5.1-5.5.2;
    6-DOF GraspNet's refinement ascends p): its gradient p(1 − p)∇logit vanishes where p → 0,
    the plateau far from grasps the thesis blames; `log`, −log p, whose gradient (1 − p)∇logit
    does not. Near a grasp (p → 1) both have the same gradient."""
    if form not in CLASSIFIER_COSTS:
        raise ValueError(f"form must be one of {CLASSIFIER_COSTS}, got {form!r}")
    code = code.detach().float()

    def energy(H: torch.Tensor, phase: float) -> torch.Tensor:
        logit = classifier.logit(H.float(), code)
        cost = -F.logsigmoid(logit) if form == "log" else torch.sigmoid(-logit)
        return cost.to(H.dtype)

    return energy


def _hinge(gap: torch.Tensor, margin: float) -> torch.Tensor:
    return (torch.relu(margin - gap) / margin) ** 2


class PickCosts:
    """J(τ, k) of one scene (module docstring).

    Args:
        kinematics: `BatchedKinematics` of `iiwa14_gripper` with the frame `PALM_FRAME`.
        start: q_0 (7,); mug_pose: H_w^o (4, 4); mug_center, mug_radius: the bounding sphere.
        obstacles: the scene's obstacle spheres; joint_low, joint_high: the arm's range (7,).
        grasp_energy: E(H, k) of the palm in the mug's frame; weights: the ω_j.
    """

    def __init__(
        self,
        kinematics: BatchedKinematics,
        start: torch.Tensor,
        mug_pose: torch.Tensor,
        mug_center: torch.Tensor,
        mug_radius: float,
        obstacles: tuple[Obstacle, ...],
        joint_low: torch.Tensor,
        joint_high: torch.Tensor,
        grasp_energy: GraspEnergy,
        weights: CostWeights | None = None,
        preferred_approach: torch.Tensor | None = None,
    ):
        dtype, device = kinematics.sphere_radii.dtype, kinematics.sphere_radii.device
        start = start.to(dtype=dtype, device=device)
        self.kinematics, self.start, self.grasp_energy = kinematics, start, grasp_energy
        self.weights = weights or CostWeights()
        self.preferred_approach = None
        if preferred_approach is not None:
            direction = torch.as_tensor(preferred_approach, dtype=dtype, device=device)
            self.preferred_approach = direction / torch.linalg.norm(direction)
        self.mug_inverse = torch.linalg.inv(mug_pose)
        self.mug_center, self.mug_radius = mug_center, mug_radius
        self.obstacle_centers = torch.tensor([o.center for o in obstacles], dtype=dtype, device=device).reshape(-1, 3)
        self.obstacle_radii = torch.tensor([o.radius for o in obstacles], dtype=dtype, device=device)
        self.radii = kinematics.sphere_radii
        self.over_table = torch.as_tensor(over_table(kinematics.robot), device=device)
        self.hand = kinematics.sphere_joints >= HAND_FROM_JOINT
        self.lift = torch.tensor([0.0, 0.0, LIFT], dtype=dtype, device=device)
        self.low, self.high = joint_low + LIMIT_MARGIN, joint_high - LIMIT_MARGIN
        self.fingers_open = torch.full((2,), 0.04, dtype=dtype, device=device)
        self.velocity_limits = torch.as_tensor(
            kinematics.robot.velocity_limits[: start.shape[-1]], dtype=dtype, device=device
        )

    def checked_configurations(self, trajectories: torch.Tensor) -> torch.Tensor:
        """(P, 2T, 7): each waypoint and the point halfway to it from the previous one (q_0 first)."""
        previous = torch.cat([self.start.expand_as(trajectories[:, :1]), trajectories[:, :-1]], dim=1)
        halfway = (previous + trajectories) / 2
        return torch.stack([halfway, trajectories], dim=2).reshape(trajectories.shape[0], -1, trajectories.shape[-1])

    def costs(self, trajectories: torch.Tensor, phase: float) -> dict[str, torch.Tensor]:
        """Each c_j (P,) of trajectories (P, T, 7) at grasp phase k (module docstring)."""
        margin = self.weights.margin
        checked = self.checked_configurations(trajectories)
        q = torch.cat([checked, self.fingers_open.expand(*checked.shape[:-1], 2)], dim=-1)
        joint_poses = self.kinematics.joint_poses(q)
        centers = self.kinematics.sphere_centers(q, joint_poses)  # (P, C, S, 3)
        radii = self.radii
        costs = {}
        lifted = centers[:, -1:, self.hand] + self.lift
        costs["collision"] = self._obstacle_cost(centers, radii) + self._obstacle_cost(lifted, radii[self.hand])
        table_gaps = centers[..., self.over_table, 2] - radii[self.over_table]
        costs["table"] = _hinge(table_gaps, margin / 2).sum(dim=(1, 2))
        before_approach = centers[:, :-3]
        mug_gaps = torch.linalg.norm(before_approach - self.mug_center, dim=-1) - radii - self.mug_radius
        costs["mug"] = _hinge(mug_gaps, margin).sum(dim=(1, 2))
        palms = self.kinematics.frame_pose(q[:, -3:], PALM_FRAME, joint_poses[:, -3:])  # q_{T-1}, halfway, q_T
        grasp, before = palms[:, 2], palms[:, 0]
        in_mug = self.mug_inverse @ grasp
        costs["grasp"] = self.grasp_energy(in_mug, phase)
        if self.preferred_approach is None:
            costs["preference"] = torch.zeros_like(costs["grasp"])
        else:
            costs["preference"] = 1.0 - in_mug[:, :3, 2] @ self.preferred_approach
        tcp = grasp[:, :3, 3] + TCP_OFFSET * grasp[:, :3, 2]
        outside = torch.relu(torch.linalg.norm(tcp - self.mug_center, dim=-1) - self.mug_radius)
        costs["reach"] = (outside / REACH_SCALE) ** 2
        backed = grasp[:, :3, 3] - APPROACH * grasp[:, :3, 2]
        costs["approach"] = ((before[:, :3, 3] - backed) ** 2).sum(-1) / APPROACH**2 + 0.5 * (
            (before[:, :3, :3] - grasp[:, :3, :3]) ** 2
        ).sum(dim=(-2, -1))
        costs["smoothness"] = acceleration_cost(trajectories, self.start)
        segments = torch.diff(trajectories, dim=1, prepend=self.start.expand_as(trajectories[:, :1])).abs()
        allowed = SPEED_SHARE * self.velocity_limits * MOVE_S / trajectories.shape[1]
        costs["speed"] = ((torch.relu(segments - allowed) / LIMIT_MARGIN) ** 2).sum(dim=(1, 2))
        beyond = torch.relu(trajectories - self.high) + torch.relu(self.low - trajectories)
        costs["limits"] = ((beyond / LIMIT_MARGIN) ** 2).sum(dim=(1, 2))
        return costs

    def _obstacle_cost(self, centers: torch.Tensor, radii: torch.Tensor) -> torch.Tensor:
        """Σ relu(margin − gap)² / margin² of spheres (P, C, S, 3), (S,) against the obstacles -> (P,)."""
        if not len(self.obstacle_radii):
            return torch.zeros_like(centers[:, 0, 0, 0])
        distances = torch.cdist(centers.reshape(-1, centers.shape[-2], 3), self.obstacle_centers[None])
        gaps = distances.reshape(*centers.shape[:-1], -1) - radii[:, None] - self.obstacle_radii
        return _hinge(gaps, self.weights.margin).sum(dim=(1, 2, 3))

    def total(self, trajectories: torch.Tensor, phase: float, weights: CostWeights | None = None) -> torch.Tensor:
        """J(τ, k) = Σ ω_j c_j (P,), with the constructor's weights or `weights`."""
        weights = asdict(weights or self.weights)
        return sum(weights[name] * cost for name, cost in self.costs(trajectories, phase).items())
