"""The SE(3)-DiF checkpoint that ships with mg: where it came from, and that its grasps hold on
a mug it never saw."""

import numpy as np
import pytest
import torch

from mg_envs.grasp_mug.family import is_held_out, mug_family
from mg_envs.grasp_mug.grasp_check import GraspChecker
from mg_policies.grasp.checkpoint import load_grasp_dif, shipped_checkpoint, shipped_provenance
from mg_policies.grasp.codes import fit_code
from mg_policies.grasp.sampling import sample_grasps


def test_the_shipped_model_records_how_it_was_made():
    model, info, trainer_state = load_grasp_dif(shipped_checkpoint())
    assert trainer_state is None  # the weights alone: ~350 KB
    assert info["provenance"] == shipped_provenance() and "mg train grasp-dif" in info["provenance"]["command"]
    assert info["iteration"] == info["settings"]["iterations"]
    assert info["dataset"] == {"count": 40, "grasps_per_mug": 200, "seed": 0}
    assert model.codes.num_embeddings == len(info["training_mugs"]) == 32
    assert not any(is_held_out(i) for i in info["training_mugs"])


@pytest.mark.slow  # end to end, over ten seconds: .ci/run's second pass
def test_its_grasps_hold_on_a_held_out_mug(one_torch_thread):
    """Mug 19 is held out; `mg eval grasp` measured 67 % of 200 samples holding there (the
    dataset's antipodal candidates hold 38 % over all mugs)."""
    model, _, _ = load_grasp_dif(shipped_checkpoint())
    mug = mug_family(40, seed=0)[19]
    code = fit_code(model, mug, seed=0)
    poses = sample_grasps(model, code, 40, generator=torch.Generator().manual_seed(0)).numpy()
    checker = GraspChecker(mug)
    held = np.mean([checker.check(pose).success for pose in poses])
    assert held >= 0.4
