"""SGPA: the prior adaptor, the network, its loss, presets, training command and estimators, on
analytic sphere shards and observations (nothing is rendered)."""
import dataclasses
import inspect
import json
import re

import numpy as np
import pytest
import torch

from perception import CheckpointError, list_estimators, make_estimator
from perception.baselines.sgpa import train as train_sgpa
from perception.baselines.sgpa.config import SGPAConfig, SGPALossConfig, SGPAModelConfig, get_sgpa_config
from perception.baselines.sgpa.estimator import MAKE_SGPA, SGPA_CHECKPOINT, SGPAEstimator
from perception.baselines.sgpa.loss import SGPALoss
from perception.baselines.sgpa.model import SGPANet
from perception.baselines.shard_stream import make_loader
from perception.baselines.spd.config import SPDConfig, get_spd_config
from perception.baselines.spd.data import spd_stream
from perception.baselines.spd.loss import SPDLoss
from perception.stereopose.losses import chamfer_squared
from perception.training.checkpoint import CHECKPOINT_ROOT, load_checkpoint, load_state_dict, save_checkpoint
from perception.training.config import apply_overrides
from tests.perception.baselines.conftest import TINY_SGPA, tiny_dfnet_config, tiny_sgpa_config
from tests.perception.baselines.synthetic_spheres import sphere_observation, write_sphere_shards

NAMES = ("sgpa_completed", "sgpa_raw", "sgpa_gtdepth")


@pytest.fixture(scope="module")
def sphere_shards(tmp_path_factory):
    return write_sphere_shards(tmp_path_factory.mktemp("spheres"))


def _batch(root, config, n=4):
    stream, _ = spd_stream(root, config)
    return next(iter(make_loader(stream, n)))


def _net(config):
    torch.manual_seed(0)
    return SGPANet(config.model).eval()


@pytest.mark.parametrize("k", [0, 8])
def test_outputs_have_spd_shapes_plus_adapted_prior_features_and_structure_points(sphere_shards, k):
    cfg = tiny_sgpa_config(k)
    batch = _batch(sphere_shards, cfg)
    with torch.no_grad():
        out = _net(cfg).forward_batch(batch)
    b, m = batch["rgb"].shape[0], cfg.model
    assert out["nocs"].shape == (b, m.n_points, 3) and out["assign"].shape == (b, m.n_points, m.n_prior_points)
    assert torch.allclose(out["assign"].sum(-1), torch.ones(b, m.n_points))
    assert out["reconstruction"].shape == (b, m.n_prior_points, 3) and out["deformation"].abs().max() < 0.05
    assert out["prior_features"].shape == (b, m.n_prior_points, m.local_dim)
    if k:
        assert out["structure"].shape == (b, k, 3)
        lo, hi = batch["points"].amin(1, keepdim=True), batch["points"].amax(1, keepdim=True)
        assert bool(((out["structure"] >= lo - 1e-5) & (out["structure"] <= hi + 1e-5)).all())  # convex combos
    else:
        assert "structure" not in out


@pytest.mark.parametrize("k", [0, 8])
def test_the_adapted_prior_depends_on_the_observed_points_but_not_on_their_order(sphere_shards, k):
    cfg = tiny_sgpa_config(k)
    batch, net = _batch(sphere_shards, cfg), _net(cfg)
    perm = torch.randperm(cfg.model.n_points, generator=torch.Generator().manual_seed(1))
    shuffled = {**batch, "uv": batch["uv"][:, perm], "points": batch["points"][:, perm]}
    moved = {**batch, "points": batch["points"] * torch.tensor([1.0, -1.0, 1.0]) + 0.3}
    with torch.no_grad():
        out, out_shuffled, out_moved = (net.forward_batch(x) for x in (batch, shuffled, moved))
        spd_features = net.prior.local(out["prior"])
    for key in ("prior_features", "reconstruction", "deformation"):
        assert torch.allclose(out[key], out_shuffled[key], atol=1e-5), key
    assert torch.allclose(out["nocs"][:, perm], out_shuffled["nocs"], atol=1e-5)
    change = (out["prior_features"] - out_moved["prior_features"]).abs().amax(dim=(1, 2))
    assert bool((change > 1e-3).all())                       # every sample's prior features follow its points
    assert not torch.allclose(out["reconstruction"], out_moved["reconstruction"])
    assert not torch.allclose(out["prior_features"], spd_features, atol=1e-3)  # SPD's features are adapted...
    with torch.no_grad():                                   # ... by the residual block alone
        for layer in (net.adaptor.out, net.adaptor.mlp[-1]):
            layer.weight.zero_()
            layer.bias.zero_()
        assert torch.allclose(net.forward_batch(moved)["prior_features"], spd_features, atol=1e-6)


def test_a_few_steps_lower_the_loss_on_a_fixed_tiny_batch(sphere_shards):
    cfg = tiny_sgpa_config()
    batch = _batch(sphere_shards, cfg)
    net, loss = _net(cfg).train(), SGPALoss(cfg.loss, cfg.model.point_unit)
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    history = []
    for _ in range(25):
        terms = loss(net.forward_batch(batch), batch)
        history.append({k: float(v.detach()) for k, v in terms.items()})
        opt.zero_grad()
        terms["total"].backward()
        opt.step()
    assert set(history[0]) == {"total", "corr", "chamfer", "entropy", "deform", "lowrank"}
    assert history[-1]["total"] < 0.7 * history[0]["total"]
    assert history[-1]["corr"] < history[0]["corr"] and history[-1]["lowrank"] < history[0]["lowrank"]


def test_loss_is_spds_plus_the_weighted_low_rank_chamfer_in_metres():
    g = torch.Generator().manual_seed(0)
    points = torch.randn(2, 16, 3, generator=g)
    out = {"nocs": torch.rand(2, 16, 3, generator=g), "reconstruction": torch.rand(2, 8, 3, generator=g),
           "logits": torch.randn(2, 16, 8, generator=g), "deformation": 0.01 * torch.randn(2, 8, 3, generator=g)}
    batch = {"nocs": torch.rand(2, 16, 3, generator=g), "model_points": torch.rand(2, 32, 3, generator=g),
             "points": points}
    cfg = dataclasses.replace(SGPALossConfig(), w_lowrank=2.0)
    spd = SPDLoss(cfg)(out, batch)["total"]
    loss = SGPALoss(cfg, point_unit=0.1)
    exact = loss({**out, "structure": points.flip(1)}, batch)           # the points themselves: no low-rank cost
    assert float(exact["lowrank"]) < 1e-8 and torch.allclose(exact["total"], spd)
    off = loss({**out, "structure": points[:, :4] + 0.5}, batch)
    expected = chamfer_squared(points[:, :4] + 0.5, points).mean() * 0.01
    assert torch.allclose(off["lowrank"], expected) and torch.allclose(off["total"], spd + 2.0 * expected)
    assert float(loss(out, batch)["lowrank"]) == 0.0                    # structure_points = 0


def test_presets_are_spds_plus_sgpas_adaptor_and_every_field_has_a_docstring():
    paper, cpu = get_sgpa_config("paper"), get_sgpa_config("cpu")
    m = paper.model
    assert (m.attention_heads, m.attention_dim, m.structure_points, paper.loss.w_lowrank) == (4, 64, 128, 1.0)
    for sgpa, spd in ((paper, get_spd_config("paper")), (cpu, get_spd_config("cpu"))):
        shared = {f.name for f in dataclasses.fields(spd.model)}
        assert {k: v for k, v in dataclasses.asdict(sgpa.model).items() if k in shared} == dataclasses.asdict(spd.model)
        assert sgpa.train == spd.train and sgpa.data == spd.data
        assert SGPAConfig.from_json(sgpa.to_json()) == sgpa
    for name in ("model", "loss", "data", "train"):
        assert f"`{name}`" in SGPAConfig.__doc__
    for section in (SGPAModelConfig, SGPALossConfig):
        source = inspect.getsource(section)
        for name in section.__dict__["__annotations__"]:
            line = next(line for line in source.splitlines() if line.strip().startswith(f"{name}:"))
            assert source.split(line, 1)[1].lstrip().startswith('"""'), f"{section.__name__}.{name}"
    with pytest.raises(ValueError, match="divide"):
        SGPANet(apply_overrides(tiny_sgpa_config(), ["model.attention_heads=3"]).model)


def test_the_shipped_spd_checkpoint_is_not_taken_for_an_sgpa_one():
    with pytest.raises(CheckpointError, match="does not match.*missing.*sgpa.train"):
        load_checkpoint(CHECKPOINT_ROOT / "spd", SGPAConfig, lambda c: SGPANet(c.model), MAKE_SGPA)


@pytest.mark.parametrize("name", NAMES)
def test_a_missing_checkpoint_names_the_directory_and_the_command_that_makes_it(tmp_path, name):
    assert name in list_estimators()
    assert SGPA_CHECKPOINT == CHECKPOINT_ROOT / "sgpa"
    assert inspect.signature(SGPAEstimator.__init__).parameters["checkpoint"].default == SGPA_CHECKPOINT
    assert "python -m perception.baselines.sgpa.train --config cpu" in MAKE_SGPA
    with pytest.raises(CheckpointError, match=f"{re.escape(str(tmp_path / 'sgpa'))}.*{re.escape(MAKE_SGPA)}"):
        make_estimator(name, checkpoint=tmp_path / "sgpa", device="cpu")


def _argv(data, out, steps, resume=False):
    argv = ["--data", str(data), "--val-data", str(data), "--out", str(out), "--steps", str(steps),
            "--workers", "0", "--device", "cpu", "--no-progress"]
    for item in [*TINY_SGPA, "train.log_every=1", "train.val_every=2", "train.checkpoint_every=2",
                 "train.val_batches=1"]:
        argv += ["--set", item]
    return argv + (["--resume"] if resume else [])


def _check(estimator, obs, estimates):
    assert {e.slot for e in estimates} | set(estimator.last_failures) == {s for s, _ in obs.slots()}
    for e in estimates:
        assert e.problems() == [] and e.category == dict(obs.slots())[e.slot] and e.score > 0


def test_training_command_writes_resumes_and_its_checkpoint_loads_into_every_variant(tmp_path, sphere_shards):
    out = tmp_path / "sgpa"
    first = train_sgpa.main(_argv(sphere_shards, out, 3))
    assert first["steps"] == 3 and first["finished"] and first["final_val"] is not None
    assert first["command"].startswith("python -m perception.baselines.sgpa.train ")
    assert "lowrank" in first["final_losses"] and first["parameters"] == sum(
        p.numel() for p in SGPANet(tiny_sgpa_config().model).parameters())
    for name in ("model.pt", "config.json", "train.json", "loss_log.jsonl", "loss_curve.png", "resume/state.pt"):
        assert (out / name).is_file(), name
    resumed = train_sgpa.main(_argv(sphere_shards, out, 4, resume=True))
    assert resumed["steps"] == 4 and json.loads((out / "train.json").read_text())["steps"] == 4
    with pytest.raises(CheckpointError, match="not a valid SPDConfig"):     # SPD refuses an SGPA checkpoint
        load_checkpoint(out, SPDConfig, lambda c: None)

    obs, depth_gt = sphere_observation()
    stored = load_state_dict(out)
    dfnet = save_checkpoint(tmp_path / "dfnet", *_tiny_dfnet())
    for name in NAMES:
        estimator = make_estimator(name, checkpoint=out, dfnet_checkpoint=dfnet, device="cpu")
        assert estimator.name == name and estimator.uses_ground_truth == (name == "sgpa_gtdepth")
        assert isinstance(estimator.model, SGPANet)
        assert all(torch.equal(estimator.model.state_dict()[k], v) for k, v in stored.items())
        estimates = estimator.estimate(obs, ground_truth={"depth_gt": depth_gt}) if estimator.uses_ground_truth \
            else estimator.estimate(obs)
        _check(estimator, obs, estimates)
    raw = make_estimator("sgpa_raw", checkpoint=out, device="cpu")
    assert raw.estimate(dataclasses.replace(obs, depth=np.zeros_like(obs.depth))) == []
    assert all("too few valid depth points" in r for r in raw.last_failures.values())
    with pytest.raises(ValueError, match="ground_truth_maps=True"):
        make_estimator("sgpa_gtdepth", checkpoint=out, device="cpu").estimate(obs)


def _tiny_dfnet():
    from perception.baselines.dfnet.model import DFNet

    config = tiny_dfnet_config()
    return DFNet(config.model), config, {"command": "tests"}

