"""One error hierarchy: every error mg raises on purpose is an `MgError` and the builtin it refines."""

import pytest

from mg_envs import errors


@pytest.mark.parametrize(
    ("error", "builtin"),
    [(errors.UsageError, ValueError), (errors.SceneError, ValueError), (errors.CheckpointError, ValueError),
     (errors.PeerError, RuntimeError)],  # fmt: skip
)
def test_each_error_is_an_mg_error_and_its_builtin(error, builtin):
    assert issubclass(error, errors.MgError) and issubclass(error, builtin)


def test_the_layers_raise_the_shared_classes():
    from mg_envs.cage_reach.scenes import load_scene
    from mg_policies.common.checkpoints import load_payload

    with pytest.raises(errors.MgError, match="scene"):
        load_scene({"obstacles": "nope"})
    with pytest.raises(errors.CheckpointError):
        load_payload(__file__, "field")
