"""Fixtures shared by the whole suite."""

import pytest
import torch

import mg_envs  # noqa: F401  (first: on a machine without a display it sets MUJOCO_GL=egl before a test imports mujoco)


@pytest.fixture
def one_torch_thread():
    """Small-tensor work runs many times slower with 2 intra-op threads when the other core is
    busy (shared 2-core machines); one thread is as fast when it is idle."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
