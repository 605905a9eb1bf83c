"""S²: the unit sphere in R³ (a manifold, not a group).

Conventions (batching, dtype and device: see ``mg_envs.lie``):

* points x are unit 3-vectors, shape (..., 3); tangent vectors v at x are ambient
  3-vectors with v·x = 0.
* ``exp(x, v) = cos‖v‖·x + (sin‖v‖/‖v‖)·v`` (geodesic); ``log(x, y)`` is its
  inverse on ‖v‖ < π, with ‖log(x, y)‖ = arccos(x·y). At the antipode y = −x the
  direction is undefined; ``log`` then returns π times the first basis vector.
* ``step(x, v, dt) = exp(x, dt·P_x v)`` renormalised integrates an ambient velocity field
  v(x), P_x the projection onto T_x S².
* ``tangent_basis(x)`` (..., 3, 2) is the orthonormal frame of Duff et al. 2017
  ("Building an orthonormal basis, revisited", JCGT 6(1)) with the sign fixed to
  +1: smooth on S² minus the south pole −e_z, right-handed (b1 × b2 = x). At −e_z
  itself it falls back to b1 = −e_x, b2 = e_y. 2-D coordinates u of a tangent vector
  are v = E(x)·u.
"""

import math

import torch

from mg_envs.lie import _common
from mg_envs.lie._taylor import sinc, sinc_residual, theta_over_sin, versinc

__all__ = [
    "distance",
    "exp",
    "exp_coords",
    "exp_coords_jacobian",
    "log",
    "log_coords",
    "project_tangent",
    "random",
    "step",
    "tangent_basis",
]


def _dot(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    return (a * b).sum(-1)


def _check(x: torch.Tensor, v: torch.Tensor, v_name: str) -> None:
    _common.check_vector(x, 3, "x")
    _common.check_vector(v, 3, v_name)


def project_tangent(x: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Orthogonal projection of the ambient vector v onto T_x S²: v − (x·v)x."""
    _check(x, v, "v")
    return v - _dot(x, v)[..., None] * x


def exp(x: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Geodesic from x with initial velocity v: cos θ·x + (sin θ/θ)·v, θ = ‖v‖."""
    _check(x, v, "v")
    t2 = _dot(v, v)
    cos = 1 - t2 * versinc(t2)
    return cos[..., None] * x + sinc(t2)[..., None] * v


def step(x: torch.Tensor, v: torch.Tensor, dt: float) -> torch.Tensor:
    """One integration step of the ambient velocity v over dt: exp(x, dt·P_x v), renormalised.

    P_x v = ``project_tangent(x, v)`` (the normal part of v is dropped), so x moves
    dt·‖P_x v‖ rad along a great circle; dividing by the norm keeps long rollouts on the
    sphere. ``mg_envs.lie.numpy_fast.s2_step`` is a numpy copy for hot loops.
    """
    y = exp(x, dt * project_tangent(x, v))
    return y / y.norm(dim=-1, keepdim=True)


def log(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Tangent v at x with exp(x, v) = y and ‖v‖ = θ = atan2(‖w‖, x·y) ∈ [0, π].

    v = (θ/sin θ)·w with w = y − (x·y)x = sin θ·(unit direction); accurate near
    the antipode as long as w is resolvable (θ ≤ π − ~1e-6 keeps ~1e-10 relative).
    """
    _check(x, y, "y")
    cos = _dot(x, y)
    w = project_tangent(x, y - cos[..., None] * x)  # second pass keeps x·w ~ eps·‖w‖
    sin2 = _dot(w, w)
    antipode = (cos < 0) & (sin2 < torch.finfo(sin2.dtype).tiny)
    ratio = theta_over_sin(torch.where(antipode, torch.ones_like(sin2), sin2), cos)
    fallback = math.pi * tangent_basis(x)[..., 0]
    return torch.where(antipode[..., None], fallback, ratio[..., None] * w)


def distance(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Geodesic distance atan2(‖x × y‖, x·y) ∈ [0, π], shape (...); x and y broadcast."""
    _check(x, y, "y")
    x, y = torch.broadcast_tensors(x, y)  # torch.cross does not broadcast over batch dimensions
    return torch.atan2(torch.linalg.vector_norm(torch.cross(x, y, dim=-1), dim=-1), _dot(x, y))


def tangent_basis(x: torch.Tensor) -> torch.Tensor:
    """Orthonormal basis E(x) = [b1, b2] (..., 3, 2) of T_x S², singular only at −e_z.

    b1 = (1 − a²k, −abk, −a), b2 = (−abk, 1 − b²k, −b), k = 1/(1 + c) for
    x = (a, b, c). For c < 0, 1 + c is evaluated as (a² + b²)/(1 − c) to avoid
    cancellation near the south pole.
    """
    _common.check_vector(x, 3, "x")
    a, b, c = x.unbind(-1)
    south = c < 0
    one_plus_c = torch.where(south, (a * a + b * b) / (1 - torch.where(south, c, 0)), 1 + c)
    pole = one_plus_c < torch.finfo(x.dtype).tiny
    k = 1 / torch.where(pole, torch.ones_like(c), one_plus_c)
    b1 = torch.stack([1 - a * a * k, -a * b * k, -a], -1)
    b2 = torch.stack([-a * b * k, 1 - b * b * k, -b], -1)
    fallback = torch.tensor([[-1.0, 0.0], [0.0, 1.0], [0.0, 0.0]], dtype=x.dtype, device=x.device)
    return torch.where(pole[..., None, None], fallback, torch.stack([b1, b2], -1))


def exp_coords(x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """exp(x, E(x)·u) for 2-D tangent coordinates u (..., 2)."""
    _common.check_vector(u, 2, "u")
    return exp(x, _common.matvec(tangent_basis(x), u))


def log_coords(x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """E(x)ᵀ·log(x, y): 2-D tangent coordinates (..., 2) of y seen from x."""
    return _common.matvec(tangent_basis(x).transpose(-1, -2), log(x, y))


def exp_coords_jacobian(x: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
    """∂ exp_coords(x, u) / ∂u (..., 3, 2) = A·(E − x uᵀ) + (C − B)·v uᵀ, v = E u.

    From d(cos θ) = −A vᵀdv and d(sin θ/θ) = (θ cos θ − sin θ)/θ³ · vᵀdv = (C − B) vᵀdv,
    with A, B, C the coefficients of ``mg_envs.lie._taylor``, and vᵀE = uᵀ.
    """
    _common.check_vector(u, 2, "u")
    E = tangent_basis(x)
    v = _common.matvec(E, u)
    t2 = _dot(u, u)[..., None, None]
    u_row = u[..., None, :]
    return sinc(t2) * (E - x[..., :, None] * u_row) + (sinc_residual(t2) - versinc(t2)) * (v[..., :, None] * u_row)


def random(shape=(), generator=None, dtype=torch.float64, device=None) -> torch.Tensor:
    """Uniform points on S² (normalised Gaussians), shape (*shape, 3)."""
    g = _common.sample(torch.randn, (*_common.batch_shape(shape), 3), generator, dtype, device)
    return g / torch.linalg.vector_norm(g, dim=-1, keepdim=True)
