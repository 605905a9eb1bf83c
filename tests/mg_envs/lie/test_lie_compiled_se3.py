"""``mg_envs.lie.compiled_se3`` does numpy_fast's operations: bitwise the same results, at
random poses and at rotation angles 0, near 0 (the series), near π and π (the other branch)."""

import math

import numpy as np
import pytest
import torch

from mg_envs.lie import compiled_se3, numpy_fast, se3


def poses_across_the_regimes() -> np.ndarray:
    generator = torch.Generator().manual_seed(2)
    axis = torch.randn(60, 3, generator=generator, dtype=torch.float64)
    axis = axis / axis.norm(dim=-1, keepdim=True)
    angles = torch.cat(
        [
            torch.zeros(5),
            torch.logspace(-12, -2, 15),
            torch.rand(20, generator=generator, dtype=torch.float64) * math.pi,
            math.pi - torch.logspace(-12, -2, 15),
            torch.full((5,), math.pi),
        ]
    )[:, None]
    translations = torch.randn(60, 3, generator=generator, dtype=torch.float64)
    return se3.exp(torch.cat([translations, angles * axis], -1)).numpy()


@pytest.mark.parametrize("pose", list(poses_across_the_regimes()))
def test_se3_log_and_right_jacobian_equal_numpy_fasts_bitwise(pose):
    pose = np.ascontiguousarray(pose)
    rotation = np.ascontiguousarray(pose[:3, :3])
    np.testing.assert_array_equal(compiled_se3.so3_log(rotation), numpy_fast.so3_log(rotation))
    xi = numpy_fast.se3_log(pose)
    np.testing.assert_array_equal(compiled_se3.se3_log(pose), xi)
    np.testing.assert_array_equal(compiled_se3.se3_right_jacobian(xi), numpy_fast.se3_right_jacobian(xi))
