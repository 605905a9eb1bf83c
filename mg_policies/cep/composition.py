"""The product of experts of CEP (thesis Eq. 4.10): the sum of the leaves' energies, scored
for N joint-acceleration particles at once, in numpy on the CPU or in torch on a device.

All leaves are linear in the joint acceleration a (`mg_policies.cep.leaves`), so their rows
stack into one matrix and a batch of particles maps to every task space by one product
(the tensor product of Alg. 6, inner loop); what remains is element-wise.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from mg_policies.arm.experts import BoundLeaf, QuadraticLeaf


class ComposedEnergy:
    """E(a) = sum of quadratic leaves + sum of bound leaves, for particles a (N, n).

    With `device=None` the arrays are numpy float64 and `score` takes numpy particles: for the
    few tens of particles of a control step, numpy's per-operation cost is a fraction of
    torch's. Otherwise they are torch tensors of `dtype` on `device` (autograd works).

    `score(a)` returns (energy of the quadratic leaves, violation of the bound leaves): the
    optimiser's ranking needs how far an infeasible particle is from feasibility, which the
    bound leaves' -inf does not tell. `energy(a)` is the full sum, -inf where violated.

    Bounds are stored one-sided, rows @ a >= lower: a finite upper bound u of a row r is the
    row -r with lower bound -u, and an infinite bound is dropped, so a violation is one
    relu per bound that can be broken.
    """

    def __init__(
        self,
        quadratic: Sequence[QuadraticLeaf],
        bounds: Sequence[BoundLeaf],
        device: torch.device | str | None = "cpu",
        dtype: torch.dtype = torch.float32,
    ):
        if not quadratic and not bounds:
            raise ValueError("a composed energy needs at least one leaf")
        columns = (*quadratic, *bounds)[0].rows.shape[1]
        bound_rows, bound_lower = [], []
        for leaf in bounds:
            below, above = np.isfinite(leaf.lower), np.isfinite(leaf.upper)
            bound_rows += [leaf.rows[below], -leaf.rows[above]]
            bound_lower += [leaf.lower[below], -leaf.upper[above]]

        def tensor(arrays: list[np.ndarray], empty_shape=(0,)) -> torch.Tensor | np.ndarray:
            array = np.concatenate(arrays) if arrays else np.zeros(empty_shape)
            return array if device is None else torch.as_tensor(array, dtype=dtype).to(device)

        q = self.quadratic_rows = sum(len(leaf.goal) for leaf in quadratic)
        self.rows_t = tensor([leaf.rows for leaf in quadratic] + bound_rows, (0, columns)).T
        vectors = tensor(
            [leaf.goal for leaf in quadratic]
            + [np.full(len(leaf.goal), -leaf.weight) for leaf in quadratic]
            + bound_lower
        )  # one host-to-device copy, then views
        self.goal, self.negative_weight, self.lower = vectors[:q], vectors[q : 2 * q], vectors[2 * q :]

    def score(self, particles):
        """(energy of the quadratic leaves (N,), total violation of the bound leaves (N,))."""
        task = particles @ self.rows_t
        residual = task[:, : self.quadratic_rows] - self.goal
        violation = (self.lower - task[:, self.quadratic_rows :]).clip(0).sum(-1)
        return (residual * residual) @ self.negative_weight, violation

    def energy(self, particles):
        """The log of the unnormalised product of experts (Eq. 4.10)."""
        energy, violation = self.score(particles)
        xp = torch if isinstance(energy, torch.Tensor) else np
        return xp.where(violation > 0, -np.inf, energy)
