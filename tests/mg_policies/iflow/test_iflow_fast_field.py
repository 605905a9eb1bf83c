"""FastSE3Field, FastSE2Field: the compiled queries of a stable field equal the torch field's velocity."""

import math

import numpy as np
import pytest
import torch

from mg_envs.lie import se2, se3
from mg_envs.lie.numpy_fast import se3_log, se3_right_jacobian, so3_log
from mg_policies.iflow import BoundedFlow, CouplingFlow, SE2Chart, SE3Chart, StableVectorField
from mg_policies.iflow.fast_field import FastSE2Field, FastSE3Field


def fitted_like(
    chart, steps: int, time_dependent: bool, seed: int = 3, depth: int = 2, speed_hidden: int = 64
) -> StableVectorField:
    """A float64 field whose weights (the latent gain's zeroed last layer included) are moved off
    their initial values, as a fit would."""
    flow = BoundedFlow(chart, steps=steps, time_dependent=time_dependent, depth=depth, seed=seed)
    field = StableVectorField(chart, flow, speed_hidden=speed_hidden)
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in field.parameters():
            parameter.add_(0.05 * torch.randn(parameter.shape, generator=generator))
    return field.double().eval()


@pytest.mark.parametrize(
    ("chart", "steps", "time_dependent", "speed_hidden"),
    [
        (SE3Chart(radius=1.0), 20, True, 64),
        (SE3Chart(half_extents=(0.4, 0.5, 0.6)), 10, False, 64),
        (SE3Chart(half_extents=(1.5, 1.5, 1.5)), 10, True, 64),  # the field of `mg eval pour`
        (SE2Chart(half_extents=(1.5, 1.5)), 20, True, 64),  # the field of `mg eval peg`
        (SE2Chart(radius=0.8), 10, False, 0),
    ],
)
def test_velocities_equal_the_torch_fields_at_1000_random_poses(chart, steps, time_dependent, speed_hidden):
    field = fitted_like(chart, steps, time_dependent, speed_hidden=speed_hidden)
    group, fast = (se3, FastSE3Field(field)) if isinstance(chart, SE3Chart) else (se2, FastSE2Field(field))
    generator = torch.Generator().manual_seed(0)
    poses, goal = group.random((1000,), generator, scale=0.5), group.random((), generator, scale=0.5)
    with torch.no_grad():
        expected = field.velocity(poses, goal.expand_as(poses)).numpy()
    found = np.stack([fast.velocity(pose, goal.numpy()) for pose in poses.numpy()])
    np.testing.assert_allclose(found, expected, rtol=0, atol=1e-9)
    assert np.abs(expected).max() > 0.1  # not a trivially small field


def test_the_se2_query_is_zero_on_the_excluded_set():
    fast = FastSE2Field(fitted_like(SE2Chart(radius=1.0), 5, False))
    half_turn = se2.exp(torch.tensor([0.1, 0.0, math.pi], dtype=torch.float64)).numpy()
    np.testing.assert_array_equal(fast.velocity(half_turn, np.eye(3)), np.zeros(3))


@pytest.mark.parametrize(
    ("chart", "steps", "depth", "speed_hidden"),
    [
        (SE3Chart(half_extents=(1.5, 1.5, 1.5)), 10, 2, 64),  # the field of `mg eval pour`
        (SE3Chart(radius=1.0), 20, 1, 0),  # no hidden-to-hidden layer, no latent gain network
        (SE3Chart(half_extents=(0.4, 0.5, 0.6)), 5, 3, 16),
    ],
)
def test_the_compiled_query_equals_the_numpy_reference_to_rounding(chart, steps, depth, speed_hidden):
    """The compiled path differs from numpy's in its tanh (numpy's own SIMD kernel against the C
    library's, one ulp apart) and the Jacobian's summation order (forward against backward):
    rounding only."""
    field = fitted_like(chart, steps, True, depth=depth, speed_hidden=speed_hidden)
    generator = torch.Generator().manual_seed(5)
    poses, goals = se3.random((1000,), generator, scale=0.5).numpy(), se3.random((1000,), generator, scale=0.5).numpy()
    compiled, reference = FastSE3Field(field), FastSE3Field(field, reference=True)
    found = np.stack([compiled.velocity(pose, goal) for pose, goal in zip(poses, goals)])
    expected = np.stack([reference.velocity(pose, goal) for pose, goal in zip(poses, goals)])
    np.testing.assert_allclose(found, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    assert np.abs(expected).max() > 0.1


def test_the_compiled_query_is_zero_on_the_excluded_set_and_takes_views():
    field = FastSE3Field(fitted_like(SE3Chart(radius=1.0), 5, False))
    half_turn = se3.exp(torch.tensor([0.1, 0.0, 0.0, 0.0, 0.0, math.pi], dtype=torch.float64)).numpy()
    np.testing.assert_array_equal(field.velocity(half_turn, np.eye(4)), np.zeros(6))
    poses = se3.random((2,), torch.Generator().manual_seed(0), scale=0.5).numpy()
    transposed = np.ascontiguousarray(poses[0].T).T  # a Fortran-ordered view of the same pose
    np.testing.assert_array_equal(field.velocity(transposed, poses[1]), field.velocity(poses[0], poses[1]))


def test_numpy_lie_functions_equal_torchs_near_zero_and_near_pi():
    generator = torch.Generator().manual_seed(1)
    axis = torch.randn(20, 3, generator=generator, dtype=torch.float64)
    axis = axis / axis.norm(dim=-1, keepdim=True)
    angles = torch.cat([torch.full((10, 1), 1e-7), torch.full((10, 1), math.pi - 1e-7)])
    xi = torch.cat([torch.randn(20, 3, generator=generator, dtype=torch.float64), angles * axis], -1)
    for pose, twist in zip(se3.exp(xi), xi):
        np.testing.assert_allclose(so3_log(pose[:3, :3].numpy()), twist[3:].numpy(), atol=1e-9)
        np.testing.assert_allclose(se3_log(pose.numpy()), se3.log(pose).numpy(), atol=1e-12)
        np.testing.assert_allclose(se3_right_jacobian(twist.numpy()), se3.right_jacobian(twist).numpy(), atol=1e-12)


def test_a_half_turn_from_the_goal_is_the_excluded_set_where_the_field_is_zero():
    fast = FastSE3Field(fitted_like(SE3Chart(radius=1.0), 5, False))
    half_turn = se3.exp(torch.tensor([0.1, 0.0, 0.0, 0.0, 0.0, math.pi], dtype=torch.float64)).numpy()
    np.testing.assert_array_equal(fast.velocity(half_turn, np.eye(4)), np.zeros(6))


def test_other_fields_are_refused():
    with pytest.raises(TypeError, match="on an SE3Chart"):
        FastSE3Field(StableVectorField(SE2Chart(radius=1.0), BoundedFlow(SE2Chart(radius=1.0))))
    with pytest.raises(TypeError, match="evaluates a BoundedFlow"):
        FastSE3Field(StableVectorField(SE3Chart(radius=1.0), CouplingFlow(6)))
    with pytest.raises(TypeError, match="FastSE2Field needs a StableVectorField on an SE2Chart"):
        FastSE2Field(StableVectorField(SE3Chart(radius=1.0), BoundedFlow(SE3Chart(radius=1.0))))
