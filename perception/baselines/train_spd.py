"""Train the SPD-style RGB-D network on crop shards, with the exact `left_depth` (corrupted by
noise, holes and pushed-back blobs) as its depth.

    python -m perception.baselines.train_spd --config cpu --data data/stereopose_train \
        [--val-data data/stereopose_val] --out assets/checkpoints/spd [--steps N | --epochs E] \
        [--batch-size B] [--lr LR] [--seed S] [--resume] [--device auto|cpu|cuda] [--set k=v ...]

One network serves `spd_completed`, `spd_raw` and `spd_gtdepth` (they differ only in the depth
they are given). Writes OUT/{model.pt, config.json, train.json, loss_log.jsonl, loss_curve.png,
resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import argparse

import torch

from perception.train_cli import (add_common_arguments, command_line, resolve_device, set_threads,
                                             shortcut_overrides, total_steps)
from perception.baselines.config_io import apply_overrides
from perception.baselines.shard_stream import endless, make_loader
from perception.baselines.spd_config import get_spd_config
from perception.baselines.spd_data import spd_stream
from perception.baselines.spd_loss import SPDLoss
from perception.baselines.spd_model import SPDNet
from perception.baselines.train_loop import LoopSpec, Schedule, run_training

MODULE = "perception.baselines.train_spd"
CURVE_TERMS = ("total", "corr", "chamfer", "entropy", "deform")


def spd_loss_fn(loss: SPDLoss):
    """(model, batch) -> loss terms."""
    def compute(model: SPDNet, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        return loss(model.forward_batch(batch), batch)
    return compute


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog=f"python -m {MODULE}", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(p)
    args = p.parse_args(argv)
    set_threads(args.threads)
    config = apply_overrides(get_spd_config(args.config), shortcut_overrides(args))
    t = config.train
    _, manifest = spd_stream(args.data, config)
    steps = total_steps(args, t.steps, manifest.samples, t.batch_size)
    device = resolve_device(args.device)
    loss = spd_loss_fn(SPDLoss(config.loss))

    def batches(start_epoch: int):
        stream, _ = spd_stream(args.data, config, seed=args.seed, augment=True, repeat=True, start_epoch=start_epoch)
        return endless(make_loader(stream, t.batch_size, t.workers))

    validate, val_spec = None, None
    if args.val_data is not None:
        val_spec = spd_stream(args.val_data, config)[1].spec()

        def validate(model: SPDNet) -> dict[str, float]:
            stream, _ = spd_stream(args.val_data, config, seed=args.seed, shuffle=False,
                                   max_samples=t.val_batches * t.batch_size)
            sums, n = {}, 0
            for batch in make_loader(stream, t.batch_size, 0):
                batch = {k: v.to(device) for k, v in batch.items()}
                out = model.forward_batch(batch)
                terms = loss(model, batch)
                terms["nocs_l1"] = (out["nocs"] - batch["nocs"]).abs().sum(-1).mean()
                for k, v in terms.items():
                    sums[k] = sums.get(k, 0.0) + float(v)
                n += 1
            return {k: v / max(n, 1) for k, v in sums.items()}

    info = {"command": command_line(MODULE, argv), "config": config.name, "data": manifest.spec(),
            "val_data": val_spec, "depth": "left_depth (exact) with corrupt_depth augmentation"}
    spec = LoopSpec(title=f"SPD '{config.name}'", model=SPDNet(config.model), config=config, loss=loss,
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
