"""Train StereoPose on shards.

    python -m perception.train --config cpu --data DIR --out assets/checkpoints/stereopose_cpu
        [--val-data DIR] [--steps N | --epochs E] [--batch-size B] [--lr LR] [--seed S]
        [--resume] [--device auto|cpu|cuda] [--max-minutes M] [--set section.field=value ...]
        [--no-back-view] [--no-parallax-attention] [--no-epipolar-loss]

The three --no-* flags are the paper's ablations A, B, C. --resume continues the optimiser,
schedule and step count from OUT/resume/state.pt (same options required); the data stream then
starts the next epoch's shuffled order. --max-minutes ends the run (checkpointed, resumable) once
that much wall time has passed, even before the last step. Writes OUT/{model.pt, config.json, train.json,
loss_log.jsonl, loss_curve.png, resume/state.pt}; commit all but resume/.
"""
from __future__ import annotations

import argparse

from perception.stereopose.config import StereoPoseConfig, apply_overrides, get_config
from perception.stereopose.shards import read_manifest
from perception.stereopose.trainer import TrainRun, train
from perception.train_cli import (add_common_arguments, command_line, resolve_device, set_threads, shortcut_overrides,
                                  total_steps)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m perception.train", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_common_arguments(p)
    p.add_argument("--no-back-view", action="store_true", help="ablation A: front-view NOCS only")
    p.add_argument("--no-parallax-attention", action="store_true", help="ablation B: no stereo fusion")
    p.add_argument("--no-epipolar-loss", action="store_true", help="ablation C: no epipolar loss")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="wall-clock limit: stop (and checkpoint) after this many minutes (> 0)")
    return p


def build_config(args: argparse.Namespace) -> StereoPoseConfig:
    """Preset + --set overrides + the CLI's shortcuts (batch size, lr, workers, ablations)."""
    overrides = shortcut_overrides(args)
    for flag, key in ((args.no_back_view, "model.back_view"), (args.no_parallax_attention, "model.parallax_attention"),
                      (args.no_epipolar_loss, "loss.epipolar")):
        if flag:
            overrides.append(f"{key}=false")
    return apply_overrides(get_config(args.config), overrides)


def main(argv: list[str] | None = None) -> dict:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.max_minutes is not None and not args.max_minutes > 0:
        parser.error(f"--max-minutes must be > 0, got {args.max_minutes}")
    set_threads(args.threads)
    config = build_config(args)
    steps = total_steps(args, config.train.steps, read_manifest(args.data).samples, config.train.batch_size)
    run = TrainRun(config=config, data=args.data, out=args.out, steps=steps, seed=args.seed,
                   device=resolve_device(args.device), val_data=args.val_data, resume=args.resume,
                   progress=not args.no_progress, command=command_line("perception.train", argv),
                   max_seconds=None if args.max_minutes is None else 60.0 * args.max_minutes)
    result = train(run)
    losses = ", ".join(f"{k} {v:.4g}" for k, v in result["final_losses"].items()
                       if k in ("total", "nocs", "chamfer", "epipolar"))
    print(f"trained {result['steps']} steps ({result['epochs']:.2f} epochs) in {result['wall_time_s']:.0f} s "
          f"on {result['device']}; final: {losses}; checkpoint in {args.out}")
    return result


if __name__ == "__main__":
    main()
