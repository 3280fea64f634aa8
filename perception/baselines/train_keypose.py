"""Train the KeyPose-style stereo keypoint network on crop shards.

    python -m perception.baselines.train_keypose --config cpu --data data/stereopose_train \
        [--val-data data/stereopose_val] --out assets/checkpoints/keypose [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

The category mean keypoints and extents used by the pose fit are computed from the training
split's instances and stored as buffers in model.pt. Writes OUT/{model.pt, config.json,
train.json, loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import argparse

import torch

from perception.train_cli import (add_common_arguments, command_line, resolve_device, set_threads,
                                             shortcut_overrides, total_steps)
from perception.baselines.config_io import apply_overrides
from perception.baselines.keypoints import category_keypoint_table
from perception.baselines.keypose_config import KeyPoseConfig, get_keypose_config
from perception.baselines.keypose_data import keypose_stream
from perception.baselines.keypose_loss import KeyPoseLoss
from perception.baselines.keypose_model import KeyPoseNet
from perception.baselines.shard_stream import endless, make_loader
from perception.baselines.train_loop import LoopSpec, Schedule, run_training

MODULE = "perception.baselines.train_keypose"
CURVE_TERMS = ("total", "uv", "disparity", "point_3d", "spread")


def keypose_model(config: KeyPoseConfig, split: str, instances: int | None) -> KeyPoseNet:
    """A fresh network with the category keypoint table of `split`'s first `instances` instances."""
    model = KeyPoseNet(config.model)
    canonical, extents = category_keypoint_table(split, instances)
    model.canonical.copy_(torch.from_numpy(canonical))
    model.mean_extents.copy_(torch.from_numpy(extents))
    return model


def keypose_loss_fn(loss: KeyPoseLoss):
    """(model, batch) -> loss terms."""
    def compute(model: KeyPoseNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model(batch["stereo"], batch["category"]), batch)
    return compute


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog=f"python -m {MODULE}", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(p)
    args = p.parse_args(argv)
    set_threads(args.threads)
    config = apply_overrides(get_keypose_config(args.config), shortcut_overrides(args))
    t = config.train
    _, manifest = keypose_stream(args.data, config)
    steps = total_steps(args, t.steps, manifest.samples, t.batch_size)
    device = resolve_device(args.device)
    criterion = KeyPoseLoss(config.loss, config.model.crop_size).to(device)
    loss = keypose_loss_fn(criterion)

    def batches(start_epoch: int):
        stream, _ = keypose_stream(args.data, config, seed=args.seed, augment=True, repeat=True,
                                   start_epoch=start_epoch)
        return endless(make_loader(stream, t.batch_size, t.workers))

    validate, val_spec = None, None
    if args.val_data is not None:
        val_spec = keypose_stream(args.val_data, config)[1].spec()

        def validate(model: KeyPoseNet) -> dict[str, float]:
            stream, _ = keypose_stream(args.val_data, config, shuffle=False, max_samples=t.val_batches * t.batch_size)
            sums, n = {}, 0
            for batch in make_loader(stream, t.batch_size, 0):
                terms = loss(model, {k: v.to(device) for k, v in batch.items()})
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                n += 1
            return {k: v / max(n, 1) for k, v in sums.items()}

    instances = manifest.raw.get("generator", {}).get("instances")
    info = {"command": command_line(MODULE, argv), "config": config.name, "data": manifest.spec(),
            "val_data": val_spec, "keypoint_table": {"split": manifest.split, "instances": instances}}
    spec = LoopSpec(title=f"KeyPose '{config.name}'", model=keypose_model(config, manifest.split, instances),
                    config=config, loss=loss, batches=batches, samples_per_epoch=manifest.samples, out=args.out,
                    steps=steps, schedule=Schedule(t.lr, t.lr_milestones, t.lr_gamma, t.grad_clip, t.log_every,
                                                   t.checkpoint_every, t.val_every),
                    curve_terms=CURVE_TERMS, info=info, validate=validate, device=device, resume=args.resume,
                    progress=not args.no_progress, seed=args.seed)
    result = run_training(spec)
    print(f"trained {result['steps']} steps ({result['epochs']:.2f} epochs) in {result['wall_time_s']:.0f} s "
          f"({result['step_time_s']:.2f} s/step) on {result['device']}; final: "
          + ", ".join(f"{k} {v:.4g}" for k, v in result["final_losses"].items()) + f"; checkpoint in {args.out}")
    return result


if __name__ == "__main__":
    main()
