"""Train DFNet depth completion on `depth-completion-shards-v1` frames.

    python -m perception.baselines.train_dfnet --config cpu --data data/depth_train \
        --val-data data/depth_test --out assets/checkpoints/dfnet [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

Writes OUT/{model.pt, config.json, train.json, loss_log.jsonl, loss_curve.png, resume/state.pt};
commit all but resume/.
"""
from __future__ import annotations

import argparse

import torch

from perception.train_cli import (add_common_arguments, command_line, resolve_device, set_threads,
                                             shortcut_overrides, total_steps)
from perception.baselines.config_io import apply_overrides
from perception.baselines.depth_dataset import depth_stream
from perception.baselines.depth_loss import DepthCompletionLoss
from perception.baselines.depth_shards import read_depth_manifest
from perception.baselines.dfnet import DFNet
from perception.baselines.dfnet_config import DFNetConfig, get_dfnet_config
from perception.baselines.shard_stream import endless, make_loader
from perception.baselines.train_loop import LoopSpec, Schedule, run_training

MODULE = "perception.baselines.train_dfnet"
CURVE_TERMS = ("total", "depth_mse", "normal", "object_rmse")


def dfnet_loss(config: DFNetConfig) -> "callable":
    """(model, batch) -> loss terms; the batch holds rgb, raw, gt, objects, K (see depth_dataset)."""
    loss = DepthCompletionLoss(config.loss, config.model.depth_min, config.model.depth_max)

    def compute(model: DFNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model(batch["rgb"], batch["raw"]), batch["gt"], batch["objects"], batch["K"])
    return compute


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog=f"python -m {MODULE}", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(p)
    args = p.parse_args(argv)
    set_threads(args.threads)
    config = apply_overrides(get_dfnet_config(args.config), shortcut_overrides(args))
    t = config.train
    manifest = read_depth_manifest(args.data)
    steps = total_steps(args, t.steps, manifest.samples, t.batch_size)
    device = resolve_device(args.device)
    loss = dfnet_loss(config)

    def batches(start_epoch: int):
        stream = depth_stream(args.data, config.data, seed=args.seed, augment=True, repeat=True,
                              start_epoch=start_epoch)
        return endless(make_loader(stream, t.batch_size, t.workers))

    validate = None
    if args.val_data is not None:
        def validate(model: DFNet) -> dict[str, float]:
            stream = depth_stream(args.val_data, config.data, shuffle=False, max_samples=t.val_batches * t.batch_size)
            sums, n = {}, 0
            for batch in make_loader(stream, t.batch_size, 0):
                terms = loss(model, {k: v.to(device) for k, v in batch.items()})
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                n += 1
            return {k: v / max(n, 1) for k, v in sums.items()}

    info = {"command": command_line(MODULE, argv), "config": config.name, "data": manifest.spec(),
            "val_data": read_depth_manifest(args.val_data).spec() if args.val_data else None}
    spec = LoopSpec(title=f"DFNet '{config.name}'", model=DFNet(config.model), config=config, loss=loss,
                    batches=batches, samples_per_epoch=manifest.samples, out=args.out, steps=steps,
                    schedule=Schedule(t.lr, t.lr_milestones, t.lr_gamma, t.grad_clip, t.log_every,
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
