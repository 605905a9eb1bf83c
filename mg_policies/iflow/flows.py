"""Diffeomorphisms f between first covers (thesis Sec. 3.3.4) and two Euclidean baselines.

Every flow maps (..., n) to (..., n) with ``forward(x̂) -> (z, J)``, J = ∂z/∂x̂ of shape
(..., n, n) computed analytically (forward-mode, no autograd), ``transform(x̂) -> z`` without
J, and ``inverse(z) -> x̂``. Every flow fixes the origin exactly, f(0) = 0, so the attractor of
the pulled-back field is the goal itself; the authors' code (LieFlows) only pins it softly
with a loss on f(0) (``fix_center``), which is not needed here.

* ``BoundedFlow`` (Eqs. 3.23-3.27): a bijection of the first cover, the identity where α = 0.
* ``CouplingFlow``: affine coupling layers (RealNVP, the thesis's "Coupling Layer", ref [242]).
* ``KernelCouplingFlow``: coupling layers whose scale and shift are linear in random Fourier
  features (Euclideanizing Flows, Rana et al. 2020, ref [187]; the thesis's "Kernel Coupling").
"""

from __future__ import annotations

import math

import torch
from torch import nn

from mg_policies.common.lipschitz import TanhMLP
from mg_policies.iflow.charts import Chart
from mg_policies.iflow.radial import RadialStretch

MAX_INVERSE_ITERATIONS = 2000
INITIAL_MONOTONE_WEIGHT = 0.01  # Σⱼ wⱼ² = 1e-4 per unit: a start within 1e-2 of eᵃx for 100 units


def _default_tolerance(dtype: torch.dtype) -> float:
    return 1e-10 if dtype == torch.float64 else 1e-5


def _eye(x: torch.Tensor) -> torch.Tensor:
    n = x.shape[-1]
    return torch.eye(n, dtype=x.dtype, device=x.device).expand(*x.shape, n)


class BoundedFlow(nn.Module):
    """z = f(x̂): K forward-Euler steps x ← x + h(x)/K of h = α·ψ̃ over t ∈ [0, 1] (Eqs. 3.24, 3.26).

    ψ̃(x) = ψ(x) − ψ(0), ψ = c·N with N a tanh MLP scaled by a certified bound of the product
    of its spectral norms (``mg_policies.common.lipschitz``), so Lip(ψ) ≤ c for any weights; ψ̃(0) = 0 makes every
    step, hence f, fix the origin. The Jacobian follows Eq. 3.25 discretised the
    same way: J ← (I + J_h(x)/K)·J with J_h = α J_ψ + ψ̃ ∇αᵀ.

    Invertibility bound. ‖ψ̃(x)‖ ≤ c‖x‖, so ‖J_h(x)‖ ≤ c·(α(x) + ‖∇α(x)‖·‖x‖) ≤ c·B with
    B the chart's ``alpha_jacobian_bound`` (1 for Eq. 3.26's α = (π − ‖x̂‖)/π), and h, being
    Lipschitz on Rⁿ (α = 0 outside Û), has Lip(h) = sup‖J_h‖ ≤ cB. The scale is c = γK/B, so
    Lip(h)/K ≤ γ < 1 (``step_lipschitz``, default 0.9). Then each step F(x) = x + h(x)/K is
    injective (‖F(x) − F(y)‖ ≥ (1 − γ)‖x − y‖) and onto Rⁿ (x = y − h(x)/K is a γ-contraction,
    Banach), with ‖J_F − I‖ ≤ γ: a diffeomorphism of Rⁿ. F is the identity wherever α = 0, i.e.
    on ∂Û and outside Û, so F maps Û onto Û: no point of Û can land outside, where every point
    is already its own image. On the ball covers a step moves x by α‖ψ̃‖/K ≤ (d/π)·cπ/K = γd
    (d = π − ‖x‖), so ‖f(x̂) − x̂‖ ≤ ((1 + γ)^K − 1)·d: f tends to the identity at ∂Û (Eq. 3.27).
    Each step is inverted by the fixed-point iteration x ← y − h(x)/K (rate γ).

    ``time_dependent=True`` feeds the step's start time t = k/K to the network, ψ(x, t): the
    flow of a time-varying field, which can move points along paths an autonomous flow cannot
    (its trajectories never cross), with the same bounds (Lip in x ≤ Lip in (x, t) ≤ c, and
    ψ̃(0, t) = 0 at every t).

    A bound on Lip(h)/K is what makes the *discretised* map a bijection: with an unbounded ψ as
    in LieFlows (``S2DynamicFlows``: a 512-unit tanh MLP, K = 5), fitting LASA S² Sshape here
    reached max ‖J_h‖/K ≈ 1.7, where nothing rules out an Euler step folding the cover.

    ``stretch_units > 0`` (ball covers only: S², SO(n)) puts a learned radial bijection R of Û
    before the steps, f = g ∘ R (``mg_policies.iflow.radial``), initialised from the data by
    ``initialise``: it moves demonstrations that move outward near ∂Û away from it, where the
    steps are free.
    """

    def __init__(
        self,
        chart: Chart,
        *,
        steps: int = 5,
        hidden: int = 128,
        depth: int = 2,
        step_lipschitz: float = 0.9,
        time_dependent: bool = False,
        stretch_units: int = 0,
        seed: int = 0,
    ):
        super().__init__()
        if steps < 1 or hidden < 1 or depth < 1:
            raise ValueError(f"steps, hidden and depth must be >= 1, got {steps}, {hidden}, {depth}")
        if not 0 < step_lipschitz < 1:
            raise ValueError(f"step_lipschitz must be in (0, 1), got {step_lipschitz}")
        if stretch_units and not getattr(chart, "ball_cover", False):
            raise ValueError(f"stretch_units needs a ball cover (S², SO(n)), not {type(chart).__name__}")
        self.chart = chart
        self.dim = n = chart.dim
        self.steps = steps
        self.step_lipschitz = step_lipschitz
        self.scale = step_lipschitz * steps / chart.alpha_jacobian_bound
        self.time_dependent = time_dependent
        self.net = TanhMLP([n + time_dependent] + [hidden] * depth + [n], lipschitz=True, seed=seed)
        self.stretch = RadialStretch(n, stretch_units) if stretch_units else None
        self._cache = None
        self.config = {
            "kind": "bounded", "steps": steps, "hidden": hidden, "depth": depth,
            "step_lipschitz": step_lipschitz, "time_dependent": time_dependent, "seed": seed,
        }  # fmt: skip
        if stretch_units:  # absent otherwise, so that older checkpoints' configs read the same
            self.config["stretch_units"] = stretch_units

    @torch.no_grad()
    def initialise(self, paths) -> None:
        """Data-dependent start of the radial stretch from the demonstrations' chart paths, a
        sequence of (T, n) tensors (``fit`` calls it)."""
        if self.stretch is not None:
            self.stretch.initialise(paths)

    def _psi(self, params, x: torch.Tensor, step: int, jacobian: bool):
        """ψ = c·N(x), or c·N(x, t) at the step's start time t = step/K when time-dependent."""
        if self.time_dependent:
            x = torch.cat([x, x.new_full((*x.shape[:-1], 1), step / self.steps)], dim=-1)
        out, J = TanhMLP.apply_params(params, x, jacobian)
        return self.scale * out, (self.scale * J[..., : self.dim] if jacobian else None)

    def _h(self, params, psi0: list[torch.Tensor], x: torch.Tensor, step: int, jacobian: bool):
        psi, J_psi = self._psi(params, x, step, jacobian)
        psi = psi - psi0[step]
        alpha, grad = self.chart.alpha_and_grad(x)
        h = alpha[..., None] * psi
        if not jacobian:
            return h, None
        return h, alpha[..., None, None] * J_psi + psi[..., :, None] * grad[..., None, :]

    def _prepare(self, x: torch.Tensor):
        """(normalised weights, ψ(0) at each step); reused across calls without autograd while the
        parameters are unchanged (a control loop), recomputed whenever gradients are on."""
        key = (x.dtype, x.device, *((p.data_ptr(), p._version) for p in self.parameters()))
        if torch.is_grad_enabled() or self._cache is None or self._cache[0] != key:
            params = self.net.effective()
            origin = x.new_zeros(self.dim)
            if self.time_dependent:
                psi0 = [self._psi(params, origin, k, jacobian=False)[0] for k in range(self.steps)]
            else:  # one ψ(0) serves every step
                psi0 = [self._psi(params, origin, 0, jacobian=False)[0]] * self.steps
            prepared = params, psi0
            if torch.is_grad_enabled():
                return prepared
            self._cache = key, prepared
        return self._cache[1]

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        params, psi0 = self._prepare(x)
        x, J = (x, _eye(x)) if self.stretch is None else self.stretch(x)
        for step in range(self.steps):
            h, J_h = self._h(params, psi0, x, step, jacobian=True)
            J = J + J_h @ J / self.steps
            x = x + h / self.steps
        return x, J

    def transform(self, x: torch.Tensor) -> torch.Tensor:
        params, psi0 = self._prepare(x)
        if self.stretch is not None:
            x = self.stretch.transform(x)
        for step in range(self.steps):
            x = x + self._h(params, psi0, x, step, jacobian=False)[0] / self.steps
        return x

    @torch.no_grad()
    def inverse(self, z: torch.Tensor, tol: float | None = None) -> torch.Tensor:
        """f⁻¹(z), each step by fixed-point iteration to a residual ‖F(x) − y‖∞ ≤ tol
        (default 1e-10 in float64, 1e-5 otherwise); not differentiable."""
        tol = _default_tolerance(z.dtype) if tol is None else tol
        params, psi0 = self._prepare(z)
        x = z
        for step in reversed(range(self.steps)):
            y = x
            for _ in range(MAX_INVERSE_ITERATIONS):
                residual = x + self._h(params, psi0, x, step, jacobian=False)[0] / self.steps - y
                if residual.abs().max() <= tol:
                    break
                x = x - residual
            else:
                raise RuntimeError(f"fixed-point inversion did not reach {tol} in {MAX_INVERSE_ITERATIONS} iterations")
        return x if self.stretch is None else self.stretch.inverse(x, tol)


class _MonotoneLayer(nn.Module):
    """Element-wise y = eᵃx + Σⱼ wⱼ² tanh(e^{uⱼ}x + βⱼ): strictly increasing, onto R (n = 1)."""

    def __init__(self, units: int, generator: torch.Generator):
        super().__init__()
        self.log_slope = nn.Parameter(torch.zeros(()))
        # small, not zero: w² has no gradient at w = 0, so zero weights would never train
        self.weights = nn.Parameter(torch.full((units,), INITIAL_MONOTONE_WEIGHT))
        self.log_rates = nn.Parameter(0.5 * torch.randn(units, generator=generator))
        self.offsets = nn.Parameter(3 * (2 * torch.rand(units, generator=generator) - 1))

    def _evaluate(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        t = torch.tanh(x * self.log_rates.exp() + self.offsets)  # (..., 1, units)
        w2 = self.weights**2
        y = self.log_slope.exp() * x + (w2 * t).sum(-1, keepdim=True)
        dy = self.log_slope.exp() + (w2 * self.log_rates.exp() * (1 - t * t)).sum(-1, keepdim=True)
        return y, dy

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        y, dy = self._evaluate(x[..., None])
        return y[..., 0], dy[..., 0]

    def inverse(self, y: torch.Tensor, tol: float) -> torch.Tensor:
        """Bisection on [(y − W)e⁻ᵃ, (y + W)e⁻ᵃ], W = Σ wⱼ² (|y − eᵃx| < W)."""
        spread = (self.weights**2).sum() + 1
        low, high = (y - spread) / self.log_slope.exp(), (y + spread) / self.log_slope.exp()
        while (high - low).max() > tol:
            mid = (low + high) / 2
            above = self(mid)[0] > y
            low, high = torch.where(above, low, mid), torch.where(above, mid, high)
        return (low + high) / 2


class CouplingFlow(nn.Module):
    """Affine coupling INN on Rⁿ (RealNVP): per layer, y_B = x_B·exp(s(x_A)) + t(x_A), y_A = x_A.

    Layers alternate the halves A = even, B = odd indices and back. s and t come from one tanh
    MLP per layer whose output layer starts at zero (the identity, as in LieFlows); the log-scale
    is bounded, s = tanh(·), so one layer scales by at most e. Centred: z = g(x̂) − g(0).
    For n = 1 there is no half to condition on: the layers are then element-wise strictly
    increasing maps eᵃx + Σⱼ wⱼ² tanh(e^{uⱼ}x + βⱼ) (``hidden`` terms each), inverted by bisection.
    """

    def __init__(self, dim: int, *, layers: int = 4, hidden: int = 100, seed: int = 0):
        super().__init__()
        if dim < 1 or layers < 1 or hidden < 1:
            raise ValueError(f"dim, layers and hidden must be >= 1, got {dim}, {layers}, {hidden}")
        self.dim = dim
        self.config = {"kind": "coupling", "dim": dim, "layers": layers, "hidden": hidden, "seed": seed}
        generator = torch.Generator().manual_seed(seed)
        if dim == 1:
            self.monotone = nn.ModuleList(_MonotoneLayer(hidden, generator) for _ in range(layers))
            return
        even, odd = list(range(0, dim, 2)), list(range(1, dim, 2))
        self._splits = [(even, odd) if i % 2 == 0 else (odd, even) for i in range(layers)]
        self.conditioners = nn.ModuleList(self._conditioner(len(a), len(b), hidden, generator) for a, b in self._splits)

    def _conditioner(self, n_in: int, n_out: int, hidden: int, generator: torch.Generator) -> nn.Module:
        seed = int(torch.randint(2**31, (), generator=generator))
        return TanhMLP([n_in, hidden, hidden, 2 * n_out], zero_last=True, seed=seed)

    def _scale_shift(self, layer: int, x_a: torch.Tensor, jacobian: bool):
        """(s, t, ∂s/∂x_A, ∂t/∂x_A) of one layer."""
        net = self.conditioners[layer]
        out, J = TanhMLP.apply_params(net.effective(), x_a, jacobian)
        n_out = out.shape[-1] // 2
        s = torch.tanh(out[..., :n_out])
        if not jacobian:
            return s, out[..., n_out:], None, None
        return s, out[..., n_out:], (1 - s * s)[..., None] * J[..., :n_out, :], J[..., n_out:, :]

    def _g(self, x: torch.Tensor, jacobian: bool) -> tuple[torch.Tensor, torch.Tensor | None]:
        J = _eye(x) if jacobian else None
        if self.dim == 1:
            for layer in self.monotone:
                x, dy = layer(x)
                J = dy[..., None] * J if jacobian else None
            return x, J
        for i, (a, b) in enumerate(self._splits):
            x_a, x_b = x[..., a], x[..., b]
            s, t, J_s, J_t = self._scale_shift(i, x_a, jacobian)
            scale = s.exp()
            y = torch.empty_like(x)
            y[..., a], y[..., b] = x_a, x_b * scale + t
            if jacobian:
                J_a, J_b = J[..., a, :], J[..., b, :]
                J_new = torch.empty_like(J)
                J_new[..., a, :] = J_a
                J_new[..., b, :] = ((x_b * scale)[..., :, None] * J_s + J_t) @ J_a + scale[..., None] * J_b
                J = J_new
            x = y
        return x, J

    def _origin(self, x: torch.Tensor) -> torch.Tensor:
        return self._g(x.new_zeros(self.dim), jacobian=False)[0]

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z, J = self._g(x, jacobian=True)
        return z - self._origin(x), J

    def transform(self, x: torch.Tensor) -> torch.Tensor:
        return self._g(x, jacobian=False)[0] - self._origin(x)

    @torch.no_grad()
    def inverse(self, z: torch.Tensor, tol: float | None = None) -> torch.Tensor:
        """g⁻¹(z + g(0)); exact layer by layer (bisection to ``tol`` for n = 1)."""
        y = z + self._origin(z)
        if self.dim == 1:
            tol = _default_tolerance(z.dtype) if tol is None else tol
            for layer in reversed(self.monotone):
                y = layer.inverse(y, tol)
            return y
        for i, (a, b) in reversed(list(enumerate(self._splits))):
            s, t, _, _ = self._scale_shift(i, y[..., a], jacobian=False)
            x = y.clone()
            x[..., b] = (y[..., b] - t) * (-s).exp()
            y = x
        return y


class _FourierFeatures(nn.Module):
    """(s, t) = W·cos(Ωx + β): Ω ~ N(0, I/σ²), β ~ U(0, 2π) fixed (buffers), W learned from zero."""

    def __init__(self, n_in: int, n_out: int, features: int, bandwidth: float, generator: torch.Generator):
        super().__init__()
        self.register_buffer("frequencies", torch.randn(features, n_in, generator=generator) / bandwidth)
        self.register_buffer("phases", 2 * math.pi * torch.rand(features, generator=generator))
        self.weight = nn.Parameter(torch.zeros(2 * n_out, features))


class KernelCouplingFlow(CouplingFlow):
    """Coupling layers with s and t linear in random Fourier features of x_A (Rana et al. 2020).

    As in the authors' ``CouplingLayer(base_network='rffn')``: ``features`` = 100 cosine
    features of bandwidth σ = 0.45, output weights from zero, and an unbounded log-scale s
    (exp(s) as in Euclideanizing Flows). n = 1 uses the element-wise layers of ``CouplingFlow``.
    """

    def __init__(self, dim: int, *, layers: int = 4, features: int = 100, bandwidth: float = 0.45, seed: int = 0):
        if not bandwidth > 0:
            raise ValueError(f"bandwidth must be > 0, got {bandwidth}")
        self._bandwidth = bandwidth
        super().__init__(dim, layers=layers, hidden=features, seed=seed)
        self.config = {
            "kind": "kernel_coupling", "dim": dim, "layers": layers, "features": features,
            "bandwidth": bandwidth, "seed": seed,
        }  # fmt: skip

    def _conditioner(self, n_in: int, n_out: int, hidden: int, generator: torch.Generator) -> nn.Module:
        return _FourierFeatures(n_in, n_out, hidden, self._bandwidth, generator)

    def _scale_shift(self, layer: int, x_a: torch.Tensor, jacobian: bool):
        rff = self.conditioners[layer]
        angle = x_a @ rff.frequencies.T + rff.phases
        out = torch.cos(angle) @ rff.weight.T
        n_out = out.shape[-1] // 2
        if not jacobian:
            return out[..., :n_out], out[..., n_out:], None, None
        J = rff.weight @ (-torch.sin(angle)[..., None] * rff.frequencies)
        return out[..., :n_out], out[..., n_out:], J[..., :n_out, :], J[..., n_out:, :]


Flow = BoundedFlow | CouplingFlow | KernelCouplingFlow
FLOWS = {"bounded": BoundedFlow, "coupling": CouplingFlow, "kernel_coupling": KernelCouplingFlow}


def flow_from_config(config: dict, chart: Chart) -> Flow:
    """Rebuild a flow from its ``config`` dict (a ``BoundedFlow`` also needs its chart)."""
    options = dict(config)
    kind = options.pop("kind")
    return FLOWS[kind](chart, **options) if kind == "bounded" else FLOWS[kind](**options)
