"""First-cover charts of S², SO(2), SO(3), SE(2), SE(3) centred at a query-time goal.

A chart maps a point x to tangent coordinates x̂ = LogMap_goal(x) in the first cover Û (the
set on which Log is a diffeomorphism, thesis Sec. 3.3.3, Eq. 3.20) and back by ``exp``. The
goal is an argument of every call, not a constructor setting, so a learned field follows a
moving target without retraining.

Conventions (tangent orders and Jacobians: ``mg_envs.lie``):

* S²: x̂ = ``s2.log_coords(goal, x)`` (2-D coordinates in the frame E(goal) of
  ``s2.tangent_basis``; at the north pole E = [e_x, e_y], LieFlows' chart), ‖x̂‖ = geodesic
  distance; Û is the open disc ‖x̂‖ < π, the excluded set the antipode −goal.
* groups: x̂ = Log(goal⁻¹·x), the offset expressed in the goal frame, x = goal·Exp(x̂). Û is
  ‖θ‖ < π for the rotation part θ (SO(2): |θ| < π); positions are unbounded for the chart,
  and the SE(n) constructor bounds the region where the flow may deform (``radius`` or
  ``half_extents`` on the translational coordinates ρ, which are the goal-frame offset when
  the rotation offset is zero); SE(n) coordinates scale ρ so that this bound reads π.
* velocities: ``velocity(x̂, x̂̇, goal)`` is the tangent vector at x = exp(x̂, goal) of a curve
  with chart velocity x̂̇ (the adjoint part A of the pullback dΦ* = A∘J_f⁻¹, Sec. 3.3.3).
  S²: an ambient 3-vector tangent at x, ``exp_coords_jacobian(goal, x̂)·x̂̇``. Groups: the
  world-aligned velocity, i.e. the derivative of the translation and the angular velocity,
  both in world axes (pinocchio's LOCAL_WORLD_ALIGNED, what an operational-space controller
  tracks): from the body twist V_b = J_r(ξ)·ξ̇, ξ = Log(goal⁻¹x) (x = goal·Exp(ξ) ⇒ x⁻¹ẋ =
  V_b^), (ṫ, ω) = (R_x v_b, R_x ω_b); for SO(3) this is R_goal·J_l(x̂)·x̂̇. SO(2): θ̇ = x̂̇.
  ``retract(x, v, dt)`` moves x along such a velocity (S²: Exp_x(v dt); groups:
  R ← Exp(ω dt)·R, t ← t + ṫ dt).
* ``alpha_and_grad(x̂)``: the scaling α of Eq. 3.26 (≥ 0, zero on and outside ∂Û) and its
  gradient; ``alpha_jacobian_bound`` ≥ sup over α > 0 of α(x̂) + ‖∇α(x̂)‖·‖x̂‖, the factor by
  which h = α·ψ̃ can exceed Lip(ψ̃) when ψ̃(0) = 0 (``BoundedFlow``): ‖J_h‖ ≤ α‖J_ψ‖ + ‖ψ̃‖‖∇α‖.
  For Eq. 3.26's α = (π − ‖x̂‖)/π it is exactly (1 − r/π) + r/π = 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

from mg_envs.lie import s2, se2, se3, so2, so3

UNIT_TOLERANCE = 1e-6  # how far from unit norm / orthonormal an input point may be


def _matvec(m: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    return (m @ v[..., None])[..., 0]


def _norm(x: torch.Tensor) -> torch.Tensor:
    return torch.linalg.vector_norm(x, dim=-1)


def _on_boundary(norm: torch.Tensor) -> torch.Tensor:
    """norm ≥ π up to rounding: the log returned a point of ∂Û (the excluded set)."""
    return norm >= math.pi * (1 - 4 * torch.finfo(norm.dtype).eps)


def linear_ball_alpha(x: torch.Tensor, radius: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Eq. 3.26's α = (R − ‖x‖)/R, clamped at 0, and its gradient −x/(R‖x‖) (0 at x = 0).

    The thesis prints (‖x‖ − π)/π for S² and SO(3): the same zero set with the sign flipped;
    the non-negative form here is the one that moves from 1 to 0 towards the boundary, as the
    thesis says of α.
    """
    norm = _norm(x)
    alpha = (1 - norm / radius).clamp_min(0)
    grad = x / (-radius * norm.clamp_min(torch.finfo(x.dtype).tiny))[..., None]  # 0 at x = 0
    return alpha, torch.where((alpha > 0)[..., None], grad, torch.zeros_like(grad))


def quadratic_ball_alpha(x: torch.Tensor, radius: float) -> tuple[torch.Tensor, torch.Tensor]:
    """α = max(0, 1 − ‖x‖²/R²), smooth inside the ball."""
    alpha = 1 - (x * x).sum(-1) / radius**2
    inside = alpha > 0
    grad = torch.where(inside[..., None], -2 * x / radius**2, torch.zeros_like(x))
    return alpha.clamp_min(0), grad


def quadratic_box_alpha(x: torch.Tensor, half_extents: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """α = Πᵢ max(0, 1 − xᵢ²/bᵢ²), smooth inside the box."""
    factors = (1 - (x / half_extents) ** 2).clamp_min(0)
    slopes = torch.where(factors > 0, -2 * x / half_extents**2, torch.zeros_like(x))
    others = [torch.cat([factors[..., :i], factors[..., i + 1 :]], -1).prod(-1) for i in range(x.shape[-1])]
    return factors.prod(-1), slopes * torch.stack(others, -1)


def _check_points(points: torch.Tensor, shape: tuple[int, ...], name: str) -> None:
    if points.ndim < len(shape) or tuple(points.shape[points.ndim - len(shape) :]) != shape:
        raise ValueError(f"{name} must have shape (..., {', '.join(map(str, shape))}), got {tuple(points.shape)}")
    if not torch.isfinite(points).all():
        raise ValueError(f"{name} must be finite")


def _check_rotations(R: torch.Tensor, name: str) -> None:
    eye = torch.eye(R.shape[-1], dtype=R.dtype, device=R.device)
    error = (R.transpose(-1, -2) @ R - eye).abs().amax(dim=(-1, -2))
    if (error > UNIT_TOLERANCE).any() or (torch.linalg.det(R) <= 0).any():
        raise ValueError(f"{name}: rotation blocks must be orthonormal with det +1 (to {UNIT_TOLERANCE})")


def _check_homogeneous(T: torch.Tensor, name: str) -> None:
    bottom = torch.zeros(T.shape[-1], dtype=T.dtype, device=T.device)
    bottom[-1] = 1
    if ((T[..., -1, :] - bottom).abs() > UNIT_TOLERANCE).any():
        raise ValueError(f"{name}: the last row of a homogeneous matrix must be (0, ..., 0, 1)")
    _check_rotations(T[..., :-1, :-1], name)


class _PiBallCover:
    """The first cover Û = {‖x̂‖ < π} of S² and SO(n), with α = (π − ‖x̂‖)/π (Eq. 3.26) and the
    boundary ‖x̂‖ = π as the excluded set."""

    alpha_jacobian_bound = 1.0
    ball_cover = True  # Û is the π-ball: a bounded flow may put a radial stretch first

    def alpha_and_grad(self, x_hat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return linear_ball_alpha(x_hat, math.pi)

    def alpha(self, x_hat: torch.Tensor) -> torch.Tensor:
        return self.alpha_and_grad(x_hat)[0]

    def excluded(self, x_hat: torch.Tensor) -> torch.Tensor:
        return _on_boundary(_norm(x_hat))


class S2Chart(_PiBallCover):
    """S² at the goal: dim 2, Û = {‖x̂‖ < π}, α = (π − ‖x̂‖)/π (Eq. 3.26)."""

    dim = 2
    point_shape = (3,)

    def __init__(self):
        self.config = {"kind": "s2"}

    def log(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return s2.log_coords(goal, x)

    def exp(self, x_hat: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return s2.exp_coords(goal, x_hat)

    def velocity(self, x_hat: torch.Tensor, x_hat_dot: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return _matvec(s2.exp_coords_jacobian(goal, x_hat), x_hat_dot)

    def retract(self, x: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
        return s2.exp(x, v * dt)

    def validate(self, points: torch.Tensor, name: str = "points") -> None:
        """Raise ``ValueError`` unless ``points`` are (..., 3) unit vectors."""
        _check_points(points, self.point_shape, name)
        if ((_norm(points) - 1).abs() > UNIT_TOLERANCE).any():
            raise ValueError(f"{name} must be unit 3-vectors (points on S², to {UNIT_TOLERANCE})")


class _RotationChart(_PiBallCover):
    """SO(n) at the goal: x̂ = Log(goal⁻¹R), ‖x̂‖ < π, α = (π − ‖x̂‖)/π (Eq. 3.26); `group` is
    the `mg_envs.lie` module and `velocity` the subclass's pullback."""

    def log(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self.group.log(self.group.inverse(goal) @ x)

    def exp(self, x_hat: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return goal @ self.group.exp(x_hat)

    def retract(self, x: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
        return self.group.exp(v * dt) @ x

    def validate(self, points: torch.Tensor, name: str = "points") -> None:
        """Raise ``ValueError`` unless ``points`` are (..., n, n) rotation matrices."""
        _check_points(points, self.point_shape, name)
        _check_rotations(points, name)


class SO2Chart(_RotationChart):
    """SO(2) at the goal: dim 1, x̂ = Log(goal⁻¹R) ∈ (−π, π], α = (π − |x̂|)/π (Eq. 3.26)."""

    dim = 1
    point_shape = (2, 2)
    group = so2

    def __init__(self):
        self.config = {"kind": "so2"}

    def velocity(self, x_hat: torch.Tensor, x_hat_dot: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        batch = torch.broadcast_shapes(x_hat.shape, x_hat_dot.shape, (*goal.shape[:-2], 1))
        return x_hat_dot.expand(batch)  # abelian: J_r = Ad = 1


class SO3Chart(_RotationChart):
    """SO(3) at the goal: dim 3, x̂ = Log(goal⁻¹R), ‖x̂‖ < π, α = (π − ‖x̂‖)/π (Eq. 3.26).

    Velocity: the world angular velocity ω = R_goal·J_l(x̂)·x̂̇ (Ṙ = ω^R).
    """

    dim = 3
    point_shape = (3, 3)
    group = so3

    def __init__(self):
        self.config = {"kind": "so3"}

    def velocity(self, x_hat: torch.Tensor, x_hat_dot: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return _matvec(goal @ so3.left_jacobian(x_hat), x_hat_dot)


class _RigidChart:
    """SE(n) at the goal: x̂ = (S·ρ, θ) for Log(goal⁻¹X) = (ρ, θ); α = α_pos·α_ori (Sec. 3.3.4).

    The translational coordinates are scaled so that the workspace bound becomes radius π, like
    the rotations: S = π/R for a ball ‖ρ‖ < R (``radius``), Sᵢ = π/bᵢ for a box |ρᵢ| < bᵢ
    (``half_extents``). Without it the flows' invertibility bound would mix metres and radians
    (a 0.5 m box under ±π rotations would cut the allowed deformation ~10×); as a side effect
    the fitted MSE weighs one workspace radius like π rad.

    α = Πⱼ max(0, 1 − ‖x̂ⱼ‖²/π²) over the blocks x̂ⱼ (the position ball or each box coordinate,
    and the rotation θ): zero on the boundary of the product cover, smooth inside. The thesis's
    (π − ‖θ‖)/π has a kink on the whole subspace θ = 0 which, multiplied by α_pos·ψ with ρ ≠ 0,
    would leave h (Eq. 3.26) non-differentiable there (f only a bi-Lipschitz homeomorphism, the
    field discontinuous along θ = 0); the quadratic factor has the same zero set. (On S² and
    SO(n) the kink is at x̂ = 0 only, where the flows' ψ̃ vanishes, so Eq. 3.26's form is kept.)

    ``alpha_jacobian_bound`` = 2: with uⱼ = ‖x̂ⱼ‖²/π², Aⱼ = Π_{k≠j}(1 − u_k), α + ‖∇α‖‖x̂‖ =
    α + 2√(PQ), P = Σⱼ uⱼAⱼ², Q = Σⱼ uⱼ, and PQ ≤ (1 − α)² by induction on the blocks (adding a
    block u, a = 1 − u, turns it into (a²P + uα²)(Q + u) ≤ (1 − aα)², using αQ ≤ 1 − α and
    P ≤ 1 − α), so α + ‖∇α‖‖x̂‖ ≤ 2 − α ≤ 2.
    """

    group = se2
    rotation_group = so2
    position_dim = 2
    alpha_jacobian_bound = 2.0

    def __init__(self, *, radius: float | None = None, half_extents: Sequence[float] | None = None):
        if (radius is None) == (half_extents is None):
            raise ValueError("give exactly one workspace bound: radius (a ball) or half_extents (a box)")
        if radius is not None:
            if not radius > 0:
                raise ValueError(f"radius must be > 0, got {radius}")
            self.config = {"kind": self.kind, "radius": float(radius)}
            bounds = [float(radius)] * self.position_dim
        else:
            bounds = [float(b) for b in half_extents]
            if len(bounds) != self.position_dim or not all(b > 0 for b in bounds):
                raise ValueError(f"half_extents must be {self.position_dim} positive numbers, got {bounds}")
            self.config = {"kind": self.kind, "half_extents": bounds}
        self._scale = torch.tensor([math.pi / b for b in bounds], dtype=torch.float64)

    def _split(self, x_hat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return x_hat[..., : self.position_dim], x_hat[..., self.position_dim :]

    def _scaled(self, xi: torch.Tensor, power: int) -> torch.Tensor:
        """(S^power·ρ, θ) for a tangent vector (ρ, θ)."""
        rho, theta = self._split(xi)
        return torch.cat([rho * self._scale.to(xi) ** power, theta], -1)

    def log(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return self._scaled(self.group.log(self.group.inverse(goal) @ x), 1)

    def exp(self, x_hat: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return goal @ self.group.exp(self._scaled(x_hat, -1))

    def velocity(self, x_hat: torch.Tensor, x_hat_dot: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        body = _matvec(self.group.right_jacobian(self._scaled(x_hat, -1)), self._scaled(x_hat_dot, -1))
        R = self.group.rotation(self.exp(x_hat, goal))
        linear, angular = self._split(body)
        if self.rotation_group is so3:
            angular = _matvec(R, angular)
        return torch.cat([_matvec(R, linear), angular], -1)

    def retract(self, x: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
        linear, angular = self._split(v)
        R = self.rotation_group.exp(angular * dt) @ self.group.rotation(x)
        return self.group.from_rotation_translation(R, self.group.translation(x) + linear * dt)

    def alpha_and_grad(self, x_hat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        rho, theta = self._split(x_hat)
        if "radius" in self.config:
            a_pos, g_pos = quadratic_ball_alpha(rho, math.pi)
        else:
            a_pos, g_pos = quadratic_box_alpha(rho, torch.full_like(rho[..., 0], math.pi)[..., None])
        a_ori, g_ori = quadratic_ball_alpha(theta, math.pi)
        return a_pos * a_ori, torch.cat([a_ori[..., None] * g_pos, a_pos[..., None] * g_ori], -1)

    def alpha(self, x_hat: torch.Tensor) -> torch.Tensor:
        return self.alpha_and_grad(x_hat)[0]

    def excluded(self, x_hat: torch.Tensor) -> torch.Tensor:
        return _on_boundary(_norm(self._split(x_hat)[1]))

    def validate(self, points: torch.Tensor, name: str = "points") -> None:
        """Raise ``ValueError`` unless ``points`` are homogeneous rigid-motion matrices."""
        _check_points(points, self.point_shape, name)
        _check_homogeneous(points, name)


class SE2Chart(_RigidChart):
    """SE(2) at the goal: dim 3, x̂ = (Sρx, Sρy, θ); velocity (ṫx, ṫy, θ̇) in world axes."""

    kind = "se2"
    dim = 3
    point_shape = (3, 3)


class SE3Chart(_RigidChart):
    """SE(3) at the goal: dim 6, x̂ = (Sρ, φ); velocity (ṫ, ω) in world axes."""

    kind = "se3"
    dim = 6
    point_shape = (4, 4)
    group = se3
    rotation_group = so3
    position_dim = 3


class EuclideanChart:
    """Rⁿ in a box around the goal, e.g. a robot's joint space (the configuration-space baseline
    of the peg task, thesis Sec. 3.4.2): x̂ = S·(x − goal) with Sᵢ = π/bᵢ for the box
    |xᵢ − goalᵢ| < bᵢ (``half_extents``, one per coordinate), so that the box reads π as the
    rigid charts' does; α = Πᵢ max(0, 1 − x̂ᵢ²/π²) (``alpha_jacobian_bound`` 2, by the proof in
    ``_RigidChart`` with one block per coordinate). Nothing is excluded: the flow is the
    identity outside the box. Velocities are ẋ = x̂̇/S; ``retract`` is x + v·dt."""

    kind = "euclidean"
    alpha_jacobian_bound = 2.0

    def __init__(self, *, half_extents: Sequence[float]):
        bounds = [float(b) for b in half_extents]
        if not bounds or not all(b > 0 for b in bounds):
            raise ValueError(f"half_extents must be positive numbers, one per coordinate, got {bounds}")
        self.dim = len(bounds)
        self.point_shape = (self.dim,)
        self.config = {"kind": self.kind, "half_extents": bounds}
        self._scale = torch.tensor([math.pi / b for b in bounds], dtype=torch.float64)

    def log(self, x: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return (x - goal) * self._scale.to(x)

    def exp(self, x_hat: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return goal + x_hat / self._scale.to(x_hat)

    def velocity(self, x_hat: torch.Tensor, x_hat_dot: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return x_hat_dot / self._scale.to(x_hat_dot)

    def retract(self, x: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
        return x + v * dt

    def alpha_and_grad(self, x_hat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return quadratic_box_alpha(x_hat, torch.full_like(x_hat[..., :1], math.pi))

    def alpha(self, x_hat: torch.Tensor) -> torch.Tensor:
        return self.alpha_and_grad(x_hat)[0]

    def excluded(self, x_hat: torch.Tensor) -> torch.Tensor:
        return torch.zeros(x_hat.shape[:-1], dtype=torch.bool, device=x_hat.device)

    def validate(self, points: torch.Tensor, name: str = "points") -> None:
        """Raise ``ValueError`` unless ``points`` are finite (..., n) arrays."""
        _check_points(points, self.point_shape, name)


Chart = S2Chart | SO2Chart | SO3Chart | SE2Chart | SE3Chart | EuclideanChart
CHARTS = {
    "s2": S2Chart, "so2": SO2Chart, "so3": SO3Chart, "se2": SE2Chart, "se3": SE3Chart, "euclidean": EuclideanChart,
}  # fmt: skip


def chart_from_config(config: dict) -> Chart:
    """Rebuild a chart from its ``config`` dict."""
    options = dict(config)
    return CHARTS[options.pop("kind")](**options)
