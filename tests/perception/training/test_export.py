"""The int8 checkpoint export: a quarter of the bytes, weights back within half a step, same outputs."""
import pytest
import torch

from perception.stereopose.checkpoint import load_model, save_checkpoint
from perception.stereopose.config import get_config
from perception.stereopose.data import ShardDataset, collate
from perception.training.export import (MARKER, export_checkpoint, is_packed, pack_fp16, pack_int8,
                                          quantize_per_channel, state_bytes, unpack_state_dict)
from perception.stereopose.model import StereoPoseNet
from tests.perception.stereopose.conftest import tiny_config
from tests.perception.stereopose.synthetic_shards import write_shard_dir


@pytest.fixture(scope="module")
def shard_dir(tmp_path_factory):
    return write_shard_dir(tmp_path_factory.mktemp("shards") / "train", n_samples=4, per_shard=4, crop_size=32)


def test_per_channel_quantization_is_within_half_a_step():
    w = torch.randn(6, 4, 3, 3) * torch.tensor([1e-3, 0.1, 1.0, 10.0, 0.0, 2.0]).view(6, 1, 1, 1)
    q, scale = quantize_per_channel(w)
    assert q.dtype == torch.int8 and scale.shape == (6,) and int(q.abs().max()) == 127
    back = q.float() * scale.view(6, 1, 1, 1)
    assert torch.all((back - w).abs() <= scale.view(6, 1, 1, 1) / 2 + 1e-12)
    assert torch.equal(back[4], torch.zeros_like(back[4]))  # an all-zero channel stays zero


def test_packed_state_dict_round_trips_and_keeps_the_network_outputs(shard_dir, tmp_path):
    torch.manual_seed(0)
    config = tiny_config("model.backbone_width=16")
    net = StereoPoseNet(config).eval()
    state = net.state_dict()
    packed = pack_int8(state)
    assert is_packed(packed) and not is_packed(state)
    assert state_bytes(packed) < 0.4 * state_bytes(state)
    torch.save(packed, tmp_path / "model.pt")
    loaded = unpack_state_dict(torch.load(tmp_path / "model.pt", weights_only=True))
    assert set(loaded) == set(state) and MARKER not in loaded
    assert all(loaded[k].dtype == v.dtype and loaded[k].shape == v.shape for k, v in state.items())
    assert unpack_state_dict(state) is state  # an ordinary state_dict passes through
    copy = StereoPoseNet(config).eval()
    copy.load_state_dict(loaded)
    batch = collate(list(ShardDataset(shard_dir, config, seed=0, max_samples=2)))
    with torch.no_grad():
        a, b = net.forward_batch(batch), copy.forward_batch(batch)
    assert (a["left_front"] - b["left_front"]).abs().max() < 0.05
    with pytest.raises(ValueError, match="already packed"):
        pack_int8(packed)


def test_load_model_reads_an_int8_checkpoint_as_fp32(tmp_path, shard_dir):
    torch.manual_seed(1)
    config = tiny_config()
    net = StereoPoseNet(config).eval()
    save_checkpoint(tmp_path / "ckpt", net)
    torch.save(pack_int8(net.state_dict()), tmp_path / "ckpt" / "model.pt")
    loaded = load_model(tmp_path / "ckpt")
    expected = unpack_state_dict(pack_int8(net.state_dict()))
    assert all(torch.equal(loaded.state_dict()[k], v) for k, v in expected.items())
    batch = collate(list(ShardDataset(shard_dir, config, seed=0, max_samples=2)))
    with torch.no_grad():
        assert (loaded.forward_batch(batch)["left_back"] - net.forward_batch(batch)["left_back"]).abs().max() < 0.05


def test_paper_config_export_fits_the_checkpoint_limit():
    state = StereoPoseNet(get_config("paper")).state_dict()
    assert state_bytes(state) > 25e6 > state_bytes(pack_int8(state))


def test_fp16_storage_halves_the_bytes_and_loads_back_as_fp32_with_the_same_outputs(shard_dir, tmp_path):
    torch.manual_seed(2)
    config = tiny_config("model.backbone_width=16")
    net = StereoPoseNet(config).eval()
    save_checkpoint(tmp_path / "ckpt", net)
    (tmp_path / "ckpt" / "train.json").write_text("{}")
    before, after = export_checkpoint(tmp_path / "ckpt", "fp16")
    assert after < 0.55 * before
    stored = torch.load(tmp_path / "ckpt" / "model.pt", weights_only=True)
    assert {t.dtype for t in stored.values()} <= {torch.float16, torch.int64}
    assert "fp16" in (tmp_path / "ckpt" / "train.json").read_text()
    loaded = load_model(tmp_path / "ckpt")
    assert all(v.dtype == net.state_dict()[k].dtype for k, v in loaded.state_dict().items())
    assert all(torch.equal(loaded.state_dict()[k], v.float() if v.is_floating_point() else v)
               for k, v in stored.items())
    batch = collate(list(ShardDataset(shard_dir, config, seed=0, max_samples=2)))
    with torch.no_grad():
        a, b = net.forward_batch(batch), loaded.forward_batch(batch)
    assert (a["left_front"] - b["left_front"]).abs().max() < 5e-3
    with pytest.raises(ValueError, match="already exported"):
        export_checkpoint(tmp_path / "ckpt", "int8")
    with pytest.raises(ValueError, match="range"):
        pack_fp16({"w": torch.tensor([1e6])})
