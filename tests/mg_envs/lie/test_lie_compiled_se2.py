"""``mg_envs.lie.compiled_se2`` agrees with ``mg_envs.lie.se2`` (torch, float64) at random poses
and at rotation angles 0, near 0 (the series), near ±π and π."""

import math

import numpy as np
import pytest
import torch

from mg_envs.lie import compiled_se2, se2


def tangents_across_the_regimes() -> torch.Tensor:
    generator = torch.Generator().manual_seed(3)
    angles = torch.cat(
        [
            torch.zeros(3),
            torch.logspace(-12, -2, 10),
            (torch.rand(15, generator=generator, dtype=torch.float64) * 2 - 1) * math.pi,
            math.pi - torch.logspace(-10, -2, 10),
            -(math.pi - torch.logspace(-10, -2, 5)),
            torch.full((3,), math.pi),
        ]
    )[:, None]
    translations = torch.randn(len(angles), 2, generator=generator, dtype=torch.float64)
    return torch.cat([translations, angles], -1)


@pytest.mark.parametrize("xi", list(tangents_across_the_regimes()))
def test_se2_log_and_right_jacobian_agree_with_the_torch_group(xi):
    pose = np.ascontiguousarray(se2.exp(xi).numpy())
    expected = se2.log(torch.from_numpy(pose))
    np.testing.assert_allclose(compiled_se2.se2_log(pose), expected.numpy(), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(
        compiled_se2.se2_right_jacobian(np.ascontiguousarray(xi.numpy())), se2.right_jacobian(xi).numpy(),
        rtol=1e-12, atol=1e-12,
    )  # fmt: skip
