"""The shipped checkpoints load unchanged through the one checkpoint module and the estimators."""
import pytest
import torch

from perception.registry import make_estimator
from perception.training.checkpoint import CHECKPOINT_ROOT, load_state_dict


@pytest.mark.parametrize("name, checkpoint", [("stereopose", "stereopose_cpu"), ("keypose", "keypose"),
                                              ("spd_completed", "spd"), ("sgpa_completed", "sgpa")])
def test_each_shipped_checkpoint_loads_through_its_estimator_with_the_stored_weights(name, checkpoint):
    estimator = make_estimator(name)
    model = estimator.model
    stored = load_state_dict(CHECKPOINT_ROOT / checkpoint)
    assert set(model.state_dict()) == set(stored)
    assert all(torch.equal(model.state_dict()[k].cpu(), v) for k, v in stored.items())
    if name.endswith("_completed"):  # the completer's DFNet is the fourth shipped network
        dfnet = load_state_dict(CHECKPOINT_ROOT / "dfnet")
        assert all(torch.equal(estimator.completer.model.state_dict()[k].cpu(), v) for k, v in dfnet.items())
