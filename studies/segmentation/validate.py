"""Choose the segmenter's instance settings on validation scenes of train instances.

    python -m studies.segmentation.validate --checkpoint assets/checkpoints/segmenter \
        --data VAL_SHARDS --out results/segmentation/validation.json

VAL_SHARDS: `python -m perception.segmentation.datagen --split train --seed 1 ...` (a seed
stream apart from the training one; a test-split directory is refused: choices are never made
on test). The network runs once per view; every combination of the grid's glass threshold,
boundary threshold and smallest core is scored by COCO mask AP over all views (then by the
share of correctly associated objects), and the best is printed and written.
"""
from __future__ import annotations

import argparse
import itertools
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import torch

from assets import CATEGORIES
from envs.segmenter.association import associate
from envs.segmenter.config import InstanceConfig
from envs.segmenter.instances import ViewInstances, extract_instances
from envs.segmenter.segmenter import DEFAULT_CHECKPOINT, Segmenter
from perception.segmentation.scoring import association_outcomes, coco_mask_ap
from perception.segmentation.shards import read_segmentation_manifest
from studies.segmentation.evaluate import scored
from studies.segmentation.report import ap_line, write_json
from studies.segmentation.views import min_pixels_for, shard_scenes, view_truth

GRID = {"fg_threshold": (0.4, 0.5, 0.6), "boundary_threshold": (0.3, 0.5, 0.7), "min_core_px": (6, 12, 24)}


def grid_configs(base: InstanceConfig) -> list[InstanceConfig]:
    keys = list(GRID)
    return [replace(base, **dict(zip(keys, values))) for values in itertools.product(*(GRID[k] for k in keys))]


def score_config(config: InstanceConfig, cached: list, fx_scale: float) -> dict:
    """Mask AP and association of one instance config over the cached (scene, maps) list."""
    views, outcomes = [], []
    for scene, ((cl, bl), (cr, br)) in cached:
        size = (scene.left_rgb.shape[1], scene.left_rgb.shape[0])
        left, right = extract_instances(cl, bl, config, size), extract_instances(cr, br, config, size)
        min_px = min_pixels_for(scene.left_mask.shape)
        tl, tr = view_truth(scene.left_mask, scene.category, min_px), view_truth(scene.right_mask, scene.category, min_px)
        views += [scored(tl, left.masks, left.categories, left.scores), scored(tr, right.masks, right.categories, right.scores)]
        pairs = associate(left, right, float(scene.K[0, 0]) * fx_scale, scene.baseline, config)
        both = [k for k, s in enumerate(tl.slots) if not tl.ignore[k] and s in set(tr.slots[~tr.ignore])]
        gl = tl.masks[both]
        gr = tr.masks[[list(tr.slots).index(tl.slots[k]) for k in both]]
        outcomes += association_outcomes(gl, gr, left.masks, right.masks, pairs)
    ap = coco_mask_ap(views, CATEGORIES)
    return {"mask_ap": ap, "association_share": outcomes.count("correct") / max(len(outcomes), 1),
            "objects_both_views": len(outcomes)}


def true_instances(truth, n_categories: int = len(CATEGORIES)) -> ViewInstances:
    """The ground truth of one view as ViewInstances (certain categories, labels at its resolution)."""
    labels = np.zeros(truth.masks.shape[1:], np.int32)
    for k, m in enumerate(truth.masks):
        labels[m & (labels == 0)] = k + 1
    return ViewInstances(masks=truth.masks, categories=truth.categories, scores=np.ones(len(truth.categories)),
                         category_probs=np.eye(n_categories)[truth.categories].reshape(-1, n_categories), labels=labels)


def true_mask_association(scenes, config: InstanceConfig) -> float:
    """Share of objects (>= the pixel threshold in both views) correctly associated when the
    association is given the true masks and categories (its own error alone)."""
    outcomes = []
    for scene in scenes:
        min_px = min_pixels_for(scene.left_mask.shape)
        tl, tr = view_truth(scene.left_mask, scene.category, min_px), view_truth(scene.right_mask, scene.category, min_px)
        left, right = true_instances(tl), true_instances(tr)
        pairs = associate(left, right, float(scene.K[0, 0]), scene.baseline, config)
        truth_pairs = {(i, list(tr.slots).index(s)) for i, s in enumerate(tl.slots)
                       if not tl.ignore[i] and s in set(tr.slots[~tr.ignore])}
        outcomes += [p in set(pairs) for p in truth_pairs]
    return sum(outcomes) / max(len(outcomes), 1)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m studies.segmentation.validate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    p.add_argument("--data", type=Path, required=True, help="validation shard directory (train split)")
    p.add_argument("--scenes", type=int, default=None, help="use the first N scenes (default: all)")
    p.add_argument("--out", type=Path, default=Path("results/segmentation/validation.json"))
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args(argv)
    try:
        manifest = read_segmentation_manifest(args.data)
    except (FileNotFoundError, ValueError) as err:
        p.exit(2, f"error: {err}\n")
    if manifest.split != "train":
        p.exit(2, f"error: {args.data} holds {manifest.split!r} scenes; choices are made on train-split scenes only\n")
    torch.set_num_threads(args.threads)
    start = time.perf_counter()
    seg = Segmenter.load(args.checkpoint)
    scenes = list(shard_scenes(args.data, args.scenes))
    cached = [(s, seg.maps([s.left_rgb, s.right_rgb])) for s in scenes]
    fx_scale = seg.config.model.input_width / manifest.width
    rows = []
    for config in grid_configs(InstanceConfig()):
        r = score_config(config, cached, fx_scale)
        rows.append({"config": {k: getattr(config, k) for k in GRID}, **r})
        print(f"{rows[-1]['config']}: AP {r['mask_ap']['all']['AP']:.1f} AP50 {r['mask_ap']['all']['AP50']:.1f} "
              f"assoc {100 * r['association_share']:.1f} %", flush=True)
    best = max(rows, key=lambda r: (r["mask_ap"]["all"]["AP"], r["association_share"]))
    true_share = true_mask_association(scenes, InstanceConfig())
    result = {"command": " ".join(["python -m studies.segmentation.validate", *(sys.argv[1:] if argv is None else argv)]),
              "checkpoint": str(args.checkpoint), "data": manifest.spec(), "scenes": len(scenes),
              "base_config": asdict(InstanceConfig()), "grid": {k: list(v) for k, v in GRID.items()},
              "rows": rows, "best": best,
              "association_share_true_masks": true_share, "wall_s": time.perf_counter() - start}
    write_json(args.out, result)
    print(f"best {best['config']} on {len(scenes)} validation scenes:")
    for name in ("all", *CATEGORIES):
        print(ap_line(name, best["mask_ap"][name]))
    print(f"association {100 * best['association_share']:.1f} % of {best['objects_both_views']} objects "
          f"({100 * true_share:.1f} % given the true masks); wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
