"""NOCS error of a model on held-out samples (front and back, both views).

    result = evaluate_directory(model, "data/stereopose_val", device)    # or evaluate_batches(model, batches, device)

For every sample, M mask pixels per view are drawn (seeded, no augmentation) and the predicted
NOCS compared with the stored maps there. Reported per map ('left_front', ...): `l1` = mean over
pixels of the L1 norm of the error (sum over x, y, z; the training loss), `mae` = mean absolute
error per coordinate, `l2` = mean Euclidean error; overall and per category; means over samples.
The command is `python -m studies.stereopose.nocs_error`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

import torch

from assets import CATEGORIES
from perception.stereopose.data import ShardDataset, make_loader
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet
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
