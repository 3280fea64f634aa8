"""Training step time of a baseline config on synthetic batches of the right shapes.

    python -m studies.speed.baseline_step_time --model dfnet|spd|keypose [--config cpu] \
        [--steps 5] [--threads 2] [--json out/step_time.json]

Times forward + backward + Adam on random inputs (data loading excluded; `train.json` records
the real mean step time of a run) after one warm-up step, and prints parameters, FLOPs per
step (torch's FlopCounterMode: a load-independent figure), the median step time and the
projected time of the config's full schedule.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from perception.baselines.dfnet.model import DFNet
from perception.baselines.dfnet.config import get_dfnet_config
from perception.baselines.keypose.config import get_keypose_config
from perception.baselines.keypose.loss import KeyPoseLoss
from perception.baselines.keypose.model import KeyPoseNet
from perception.baselines.spd.config import get_spd_config
from perception.baselines.spd.loss import SPDLoss
from perception.baselines.spd.model import SPDNet
from perception.baselines.dfnet.train import dfnet_loss
from perception.baselines.keypose.train import keypose_loss_fn
from perception.baselines.spd.train import spd_loss_fn


def synthetic_setup(model: str, config_name: str, g: torch.Generator):
    """(config, network, loss fn, batch) for one baseline with random inputs of the right shapes."""
    K = torch.tensor([[300.0, 0, 160], [0, 300.0, 120], [0, 0, 1]])
    if model == "dfnet":
        cfg = get_dfnet_config(config_name)
        w, h = cfg.data.train_crop if cfg.data.train_crop[0] > 0 else (320, 240)
        b = cfg.train.batch_size
        gt = 0.5 + 0.5 * torch.rand(b, 1, h, w, generator=g)
        batch = {"rgb": torch.randn(b, 3, h, w, generator=g), "raw": gt * (torch.rand(b, 1, h, w, generator=g) > 0.3),
                 "gt": gt, "objects": torch.rand(b, h, w, generator=g) > 0.8, "K": K.expand(b, 3, 3)}
        return cfg, DFNet(cfg.model), dfnet_loss(cfg), batch
    if model == "spd":
        cfg = get_spd_config(config_name)
        m, b = cfg.model, cfg.train.batch_size
        batch = {"rgb": torch.randn(b, 3, m.crop_size, m.crop_size, generator=g),
                 "uv": torch.rand(b, m.n_points, 2, generator=g) * m.crop_size,
                 "points": torch.randn(b, m.n_points, 3, generator=g) * 0.3,
                 "category": torch.randint(0, 3, (b,), generator=g),
                 "nocs": torch.rand(b, m.n_points, 3, generator=g), "model_points": torch.rand(b, 1024, 3, generator=g)}
        return cfg, SPDNet(m), spd_loss_fn(SPDLoss(cfg.loss)), batch
    if model == "keypose":
        cfg = get_keypose_config(config_name)
        s, b = cfg.model.crop_size, cfg.train.batch_size
        box = torch.tensor([100.0, 80.0, 120.0]).expand(b, 3)
        batch = {"stereo": torch.randn(b, 6, s, s, generator=g), "category": torch.randint(0, 3, (b,), generator=g),
                 "uv": torch.rand(b, 6, 2, generator=g) * s, "disparity": torch.randn(b, 6, generator=g),
                 "points": torch.rand(b, 6, 3, generator=g) + torch.tensor([0, 0, 0.5]),
                 "valid": torch.ones(b, 6, dtype=torch.bool), "crop_left": box, "crop_right": box - torch.tensor([60.0, 0, 0]),
                 "K": K.expand(b, 3, 3), "baseline": torch.full((b,), 0.12)}
        return cfg, KeyPoseNet(cfg.model), keypose_loss_fn(KeyPoseLoss(cfg.loss, s)), batch
    raise ValueError(f"unknown model {model!r}; expected dfnet, spd or keypose")


def measure(model: str, config_name: str, steps: int = 5, seed: int = 0) -> dict:
    """{'model', 'config', 'parameters', 'batch_size', 'gflop_per_step' (forward + backward),
    'step_s' (median), 'steps_s', 'schedule_h'}."""
    g = torch.Generator().manual_seed(seed)
    cfg, net, loss, batch = synthetic_setup(model, config_name, g)
    optimizer = torch.optim.Adam(net.parameters(), lr=1e-4)
    net.train()
    with FlopCounterMode(display=False) as flops:
        loss(net, batch)["total"].backward()
    times = []
    for i in range(steps + 1):
        start = time.perf_counter()
        terms = loss(net, batch)
        optimizer.zero_grad(set_to_none=True)
        terms["total"].backward()
        optimizer.step()
        if i > 0:
            times.append(time.perf_counter() - start)
    step = float(np.median(times))
    return {"model": model, "config": config_name, "parameters": sum(p.numel() for p in net.parameters()),
            "batch_size": cfg.train.batch_size, "gflop_per_step": flops.get_total_flops() / 1e9, "threads": torch.get_num_threads(), "step_s": step,
            "steps_s": times, "config_steps": cfg.train.steps, "schedule_h": step * cfg.train.steps / 3600}


def main(argv: list[str] | None = None) -> list[dict]:
    p = argparse.ArgumentParser(prog="python -m studies.speed.baseline_step_time", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", nargs="+", default=["dfnet", "spd", "keypose"], choices=("dfnet", "spd", "keypose"))
    p.add_argument("--config", default="cpu")
    p.add_argument("--steps", type=int, default=5)
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    results = []
    for model in args.model:
        r = measure(model, args.config, args.steps)
        results.append(r)
        print(f"{model:8s} {args.config:6s} {r['parameters'] / 1e6:6.2f} M params  batch {r['batch_size']:3d}  "
              f"{r['gflop_per_step']:5.1f} GFLOP/step  {r['step_s']:.3f} s/step ({r['threads']} threads)  -> {r['config_steps']} steps = "
              f"{r['schedule_h'] * 60:.0f} min")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2))
    return results


if __name__ == "__main__":
    main()
