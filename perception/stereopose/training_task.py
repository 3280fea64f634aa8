"""StereoPose's part of the one training loop (`perception.training.loop`): the network, its loss
with the epipolar warm-up, the shard stream and the NOCS validation.

    record = train(TrainRun(config=get_config("cpu"), data=Path("data/train"), out=Path("ckpt"), steps=6000))

See `perception.training.loop` for what the run writes, resume and the wall-clock limit.
"""
from __future__ import annotations

from perception.stereopose.config import StereoPoseTrainConfig
from perception.stereopose.data import ShardDataset, make_loader
from perception.stereopose.evaluate_nocs import evaluate_batches
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet
from perception.training.loop import ModelTraining, TrainRun, learning_rate, run_training

__all__ = ["TrainRun", "train", "stereopose_training", "epipolar_scale", "learning_rate", "CURVE_TERMS"]

CURVE_TERMS = ("total", "nocs", "chamfer", "epipolar", "deform", "entropy")


def epipolar_scale(step: int, total_steps: int, train: StereoPoseTrainConfig) -> float:
    """Warm-up of the epipolar weight: 0 before `epipolar_start`, then a linear ramp to 1."""
    start, ramp = train.epipolar_start * total_steps, train.epipolar_ramp * total_steps
    if step < start:
        return 0.0
    return 1.0 if ramp <= 0 else min(1.0, (step - start + 1) / ramp)


def _validation(model: StereoPoseNet, loss_fn: StereoPoseLoss, run: TrainRun) -> dict:
    t = run.config.train
    dataset = ShardDataset(run.val_data, run.config, seed=run.seed, shuffle=False, augment=False,
                           max_samples=t.val_batches * t.batch_size)
    result = evaluate_batches(model, make_loader(dataset, t.batch_size, 0), run.device, loss_fn)
    record = dict(result["losses"])
    for surface in model.surfaces:
        record[f"nocs_l1_{surface}"] = result[f"{surface}_l1"]
    return record


def stereopose_training(run: TrainRun) -> ModelTraining:
    """The StereoPose network of `run.config` with its loss, data stream and validation."""
    cfg, t = run.config, run.config.train
    loss_fn = StereoPoseLoss(cfg.loss, cfg.model.crop_size, cfg.model.back_view)
    dataset = ShardDataset(run.data, cfg, seed=run.seed, shuffle=True, augment=True)

    def batches(epoch: int):  # one epoch, a function of the seed and the epoch alone (the loop's exact resume)
        dataset.start_epoch = epoch
        return iter(make_loader(dataset, t.batch_size, t.workers, seed=epoch))

    def warm_up(step: int, total: int) -> dict[str, float]:
        loss_fn.epipolar_scale = epipolar_scale(step, total, t)
        return {"epipolar_scale": loss_fn.epipolar_scale}

    val_spec = ShardDataset(run.val_data, cfg).manifest.spec() if run.val_data else None
    return ModelTraining(
        title=f"StereoPose '{cfg.name}'", model=StereoPoseNet(cfg),
        loss=lambda model, batch: loss_fn(model.forward_batch(batch), batch), batches=batches,
        samples_per_epoch=dataset.manifest.samples, curve_terms=CURVE_TERMS,
        info={"config": cfg.name, "data": dataset.manifest.spec(), "val_data": val_spec},
        validate=(lambda model: _validation(model, loss_fn, run)) if run.val_data else None, before_step=warm_up)


def train(run: TrainRun) -> dict:
    """Train `run.config` on `run.data` for `run.steps` steps; returns the train.json record."""
    return run_training(run, stereopose_training)
