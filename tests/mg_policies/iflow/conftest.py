"""Fixtures shared by the iFlow tests: one first-cover chart per manifold with samplers."""

import math
from dataclasses import dataclass

import pytest
import torch

from mg_envs.lie import s2, se2, se3, so2, so3
from mg_policies.iflow import EuclideanChart, S2Chart, SE2Chart, SE3Chart, SO2Chart, SO3Chart


@dataclass
class Manifold:
    """A chart with a sampler of points and of chart coordinates inside its first cover."""

    name: str
    chart: object
    random_points: object  # (n, generator) -> points
    position_scale: float = 0.0  # SE(n) chart coordinates: the workspace bound reads π

    def random_coords(self, n: int, generator: torch.Generator, max_angle: float = 0.95 * math.pi) -> torch.Tensor:
        """Chart coordinates with the rotation part uniform in the ball of radius max_angle."""
        chart = self.chart
        angle_dim = chart.dim - getattr(chart, "position_dim", 0)
        direction = torch.randn(n, angle_dim, generator=generator, dtype=torch.float64)
        direction = direction / torch.linalg.vector_norm(direction, dim=-1, keepdim=True)
        radius = max_angle * torch.rand(n, 1, generator=generator, dtype=torch.float64) ** (1 / angle_dim)
        angles = direction * radius
        if angle_dim == chart.dim:
            return angles
        rho = self.position_scale * (
            2 * torch.rand(n, chart.dim - angle_dim, generator=generator, dtype=torch.float64) - 1
        )
        return torch.cat([rho, angles], -1)

    def random_outside(self, n: int, generator: torch.Generator) -> torch.Tensor:
        """Chart coordinates on or just beyond the cover's boundary (the rotation part's norm
        π(1 + 1e-12); for the box of Rⁿ, one coordinate at ±π(1 + 1e-12))."""
        coords = self.random_coords(n, generator, max_angle=math.pi)
        if self.name == "euclidean":
            which = torch.randint(self.chart.dim, (n,), generator=generator)
            coords[torch.arange(n), which] = math.pi * (1 + 1e-12) * coords[torch.arange(n), which].sign()
            return coords
        angle_dim = self.chart.dim - getattr(self.chart, "position_dim", 0)
        angles = coords[:, -angle_dim:]
        coords[:, -angle_dim:] = angles * (1 + 1e-12) * math.pi / torch.linalg.vector_norm(angles, dim=-1, keepdim=True)
        return coords


MANIFOLDS = {
    "euclidean": Manifold(
        "euclidean",
        EuclideanChart(half_extents=(1.0, 2.0, 0.5, 3.0, 1.5)),
        lambda n, g: torch.rand(n, 5, generator=g, dtype=torch.float64) * 2 - 1,
    ),
    "s2": Manifold("s2", S2Chart(), lambda n, g: s2.random(n, g)),
    "so2": Manifold("so2", SO2Chart(), lambda n, g: so2.random(n, g)),
    "so3": Manifold("so3", SO3Chart(), lambda n, g: so3.random(n, g)),
    "se2": Manifold("se2", SE2Chart(radius=1.5), lambda n, g: se2.random(n, g, scale=0.8), position_scale=2.0),
    "se3": Manifold(
        "se3", SE3Chart(half_extents=(0.4, 0.5, 0.6)), lambda n, g: se3.random(n, g, scale=0.3), position_scale=2.0
    ),
}


@pytest.fixture(autouse=True)
def iflow_tests_use_one_torch_thread(one_torch_thread):
    """Every iFlow test runs with one torch thread (`one_torch_thread` in tests/conftest.py)."""
    yield


@pytest.fixture(params=sorted(MANIFOLDS))
def manifold(request) -> Manifold:
    return MANIFOLDS[request.param]


@pytest.fixture
def generator() -> torch.Generator:
    return torch.Generator().manual_seed(1234)


def perturb_(module: torch.nn.Module, generator: torch.Generator, scale: float) -> torch.nn.Module:
    """Add N(0, scale²) noise to every parameter (weights far from their initialisation)."""
    with torch.no_grad():
        for p in module.parameters():
            p.add_(scale * torch.randn(p.shape, generator=generator, dtype=p.dtype))
    return module


@pytest.fixture
def perturb():
    return perturb_
