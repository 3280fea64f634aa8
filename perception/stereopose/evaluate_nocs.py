"""NOCS error of a checkpoint on a held-out shard directory (front and back, both views).

    python -m perception.stereopose.evaluate_nocs --checkpoint DIR --data DIR [--out FILE.json]

For every sample, M mask pixels per view are drawn (seeded, no augmentation) and the predicted
NOCS compared with the stored maps there. Reported per map ('left_front', ...): `l1` = mean over
pixels of the L1 norm of the error (sum over x, y, z; the training loss), `mae` = mean absolute
error per coordinate, `l2` = mean Euclidean error; overall and per category; means over samples.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Iterable

import torch

from assets import CATEGORIES
from perception.stereopose.checkpoint import load_model
from perception.stereopose.data import ShardDataset, make_loader
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet
from perception.training.device import resolve_device
from perception.training.batches import batch_to


@torch.no_grad()
def evaluate_batches(model: StereoPoseNet, batches: Iterable[dict[str, torch.Tensor]],
                     device: torch.device | str, loss_fn: StereoPoseLoss | None = None) -> dict:
    """Mean NOCS errors (and loss terms when `loss_fn` is given) over `batches`, model in eval mode."""
    was_training = model.training
    model.eval()
    per_map: dict[str, dict[str, list[torch.Tensor]]] = {}
    categories, losses, batches_seen = [], {}, 0
    for batch in batches:
        batch = batch_to(batch, device)
        out = model.forward_batch(batch)
        categories.append(batch["category"].cpu())
        for surface in model.surfaces:
            for view in ("left", "right"):
                key = f"{view}_{surface}"
                err = (out[key] - batch[key]).float()
                stats = per_map.setdefault(key, {"l1": [], "mae": [], "l2": []})
                stats["l1"].append(err.abs().sum(-1).mean(-1).cpu())
                stats["mae"].append(err.abs().mean((-1, -2)).cpu())
                stats["l2"].append(err.norm(dim=-1).mean(-1).cpu())
        if loss_fn is not None:
            for k, v in loss_fn(out, batch).items():
                losses[k] = losses.get(k, 0.0) + float(v)
        batches_seen += 1
    model.train(was_training)
    if not batches_seen:
        raise ValueError("no samples to evaluate")
    category = torch.cat(categories)
    result: dict = {"samples": int(len(category)), "maps": {}}
    for key, stats in per_map.items():
        values = {name: torch.cat(v) for name, v in stats.items()}
        entry = {name: float(v.mean()) for name, v in values.items()}
        entry["per_category"] = {CATEGORIES[c]: {"samples": int((category == c).sum()),
                                                 **{n: float(v[category == c].mean()) for n, v in values.items()}}
                                 for c in range(len(CATEGORIES)) if (category == c).any()}
        result["maps"][key] = entry
    for surface in model.surfaces:
        result[f"{surface}_l1"] = sum(result["maps"][f"{v}_{surface}"]["l1"] for v in ("left", "right")) / 2
    if loss_fn is not None:
        result["losses"] = {k: v / batches_seen for k, v in losses.items()}
    return result


def evaluate_directory(model: StereoPoseNet, data: str | Path, device: torch.device | str, batch_size: int = 16,
                       seed: int = 0, max_samples: int | None = None, workers: int = 0) -> dict:
    """`evaluate_batches` over a shard directory (seeded pixel draws, no shuffling or jitter)."""
    dataset = ShardDataset(data, model.config, seed=seed, shuffle=False, augment=False, max_samples=max_samples)
    loss_fn = StereoPoseLoss(model.config.loss, model.config.model.crop_size, model.config.model.back_view)
    result = evaluate_batches(model, make_loader(dataset, batch_size, workers), device, loss_fn)
    result["data"] = dataset.manifest.spec()
    return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", required=True, help="checkpoint directory (model.pt + config.json)")
    parser.add_argument("--data", required=True, help="held-out shard directory (manifest.json)")
    parser.add_argument("--out", default=None, help="JSON file to write (default: CHECKPOINT/nocs_eval.json)")
    parser.add_argument("--batch-size", type=int, default=16)
    parser.add_argument("--max-samples", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--device", default="auto")
    parser.add_argument("--threads", type=int, default=None, help="torch CPU threads")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = resolve_device(args.device)
    model = load_model(args.checkpoint, device)
    result = evaluate_directory(model, args.data, device, args.batch_size, args.seed, args.max_samples)
    result["checkpoint"] = str(args.checkpoint)
    out = Path(args.out) if args.out else Path(args.checkpoint) / "nocs_eval.json"
    out.write_text(json.dumps(result, indent=2))
    print(f"{result['samples']} samples from {args.data}")
    for key, entry in result["maps"].items():
        print(f"  {key:12s} L1 {entry['l1']:.4f}  MAE {entry['mae']:.4f}  L2 {entry['l2']:.4f}")
    print(f"wrote {out}")
    return result


if __name__ == "__main__":
    main()
