"""Experts over joint accelerations: the common form in which the arm controllers state what
they want (thesis Sec. 4.3: CEP's leaves, RMP's Gaussians, APF's forces).

Every task-space acceleration is linear in the joint acceleration a (xddot ~ J a, Eq. 4.2), so
a task-space wish becomes one of two experts over a:

- `QuadraticLeaf` (a Gaussian expert): E(a) = -weight * ||rows @ a - goal||^2;
- `BoundLeaf` (a uniform expert): E(a) = 0 if lower <= rows @ a <= upper, else -inf.

CEP samples their product (`mg_policies.cep`), RMP resolves the product of Gaussians in closed
form and APF superposes them (`mg_policies.baselines`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class QuadraticLeaf:
    """E(a) = -weight * ||rows @ a - goal||^2."""

    rows: np.ndarray  # (d, n)
    goal: np.ndarray  # (d,)
    weight: float


@dataclass(frozen=True)
class BoundLeaf:
    """E(a) = 0 if lower <= rows @ a <= upper (element-wise), else -inf."""

    rows: np.ndarray  # (m, n)
    lower: np.ndarray  # (m,)
    upper: np.ndarray  # (m,)
