"""Batched, differentiable torch functions on Lie groups and the sphere.

Conventions shared by every module:

* pure functions batched over arbitrary leading dims ``(...)``; dtype and device
  follow the inputs; batch dims broadcast as in ``torch.matmul``. No global state.
* groups are matrix groups: SO(2) 2×2, SE(2) 3×3, SO(3) 3×3, SE(3) 4×4; for the
  rigid-motion groups the tangent puts translation FIRST, rotation last.
* right Jacobian: Exp(ξ + δ) ≈ Exp(ξ)·Exp(J_r(ξ)δ); left: Exp(ξ + δ) ≈
  Exp(J_l(ξ)δ)·Exp(ξ); J_l(ξ) = J_r(−ξ). ``adjoint(T)`` gives T·Exp(ξ)·T⁻¹ = Exp(Ad_T ξ).
* values and autograd gradients are finite at exactly zero angle (Taylor branches
  whose switch point depends on the dtype, see ``mg_envs.lie._taylor``) and accurate
  up to angles just below π; logs return rotation angles in [0, π].
* functions taking tangent vectors or points, and ``log``/``adjoint``, check the
  trailing shape (cheap, no data-dependent checks) and raise ``ValueError``.
* S² (``s2``) is a manifold, not a group: exp/log at a base point plus tangent-basis
  coordinates.

``numpy_fast`` holds numpy copies of a few of these functions for hot loops (env steps),
tested equal to them. Submodules are imported on first use, so that importing
``mg_envs.lie.numpy_fast`` does not import torch (~1.4 s).
"""

import importlib

__all__ = ["euler", "numpy_fast", "s2", "se2", "se3", "so2", "so3"]


def __getattr__(name: str):
    """``mg_envs.lie.s2`` etc.: import the submodule on first access."""
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
