"""Speed benchmark: parameters and forward+backward time per batch of a config on random inputs.

    python -m studies.speed.stereopose_speed --config cpu --batch-size 16 --threads 2 [--json OUT]

Random crops, random in-crop pixels and random targets exercise exactly the training step
(model, losses, backward, Adam update); data loading is not included.
"""
from __future__ import annotations

import argparse
import json
import time

import torch

from assets import CATEGORIES
from perception.stereopose.config import StereoPoseConfig, apply_overrides, get_config
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet, count_parameters


def random_batch(config: StereoPoseConfig, batch_size: int, generator: torch.Generator,
                 device: torch.device | str = "cpu") -> dict[str, torch.Tensor]:
    """A batch with the loader's keys and shapes, filled with random but valid values."""
    s, m = config.model.crop_size, config.model.n_sample_points

    def rand(*shape):
        return torch.rand(*shape, generator=generator)

    batch = {"left_rgb": torch.randn(batch_size, 3, s, s, generator=generator),
             "right_rgb": torch.randn(batch_size, 3, s, s, generator=generator),
             "left_uv": rand(batch_size, m, 2) * s, "right_uv": rand(batch_size, m, 2) * s,
             "category": torch.randint(0, 3, (batch_size,), generator=generator),
             "model_points": rand(batch_size, 1024, 3),
             "K": torch.tensor([[600.0, 0, 320], [0, 600.0, 240], [0, 0, 1]]).expand(batch_size, 3, 3).clone(),
             "baseline": torch.full((batch_size,), 0.12),
             "crop_left": torch.tensor([300.0, 200.0, 120.0]).expand(batch_size, 3).clone(),
             "crop_right": torch.tensor([200.0, 200.0, 120.0]).expand(batch_size, 3).clone()}
    for view in ("left", "right"):
        for surface in ("front", "back"):
            batch[f"{view}_{surface}"] = rand(batch_size, m, 3)
    if config.model.yaw_head:  # the loader's view-canonical mug fields (perception.stereopose.yaw)
        batch["yaw"] = (rand(batch_size) * 2 - 1) * torch.pi
        batch["yaw_valid"] = batch["category"] == CATEGORIES.index("mug")
    return {k: v.to(device) for k, v in batch.items()}


def time_train_step(config: StereoPoseConfig, batch_size: int, repeats: int = 5, warmup: int = 2,
                    device: str = "cpu", seed: int = 0) -> dict:
    """Mean / min wall seconds of one optimisation step, its mean process CPU seconds (all threads;
    less sensitive than wall time to other jobs on a shared machine), plus parameter counts."""
    torch.manual_seed(seed)
    model = StereoPoseNet(config).to(device).train()
    loss_fn = StereoPoseLoss(config.loss, config.model.crop_size, config.model.back_view)
    optim = torch.optim.Adam(model.parameters(), lr=config.train.lr)
    batch = random_batch(config, batch_size, torch.Generator().manual_seed(seed), device)
    times, cpu_times = [], []
    for k in range(warmup + repeats):
        if device != "cpu":
            torch.cuda.synchronize()
        start, cpu_start = time.perf_counter(), time.process_time()
        optim.zero_grad(set_to_none=True)
        loss_fn(model.forward_batch(batch), batch)["total"].backward()
        optim.step()
        if device != "cpu":
            torch.cuda.synchronize()
        if k >= warmup:
            times.append(time.perf_counter() - start)
            cpu_times.append(time.process_time() - cpu_start)
    return {"config": config.name, "batch_size": batch_size, "device": device, "threads": torch.get_num_threads(),
            "parameters": count_parameters(model), "backbone_parameters": count_parameters(model.backbone),
            "step_s_mean": sum(times) / len(times), "step_s_min": min(times),
            "step_cpu_s_mean": sum(cpu_times) / len(cpu_times),
            "samples_per_s": batch_size / (sum(times) / len(times))}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="cpu")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--json", default=None, help="also write the result to this file")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    config = apply_overrides(get_config(args.config), args.set)
    result = time_train_step(config, args.batch_size or config.train.batch_size, args.repeats, device=args.device)
    result["overrides"] = args.set
    print(json.dumps(result, indent=2))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=2)
    return result


if __name__ == "__main__":
    main()
