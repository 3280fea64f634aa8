"""Mask quality of the segmenter on test scenes of novel instances, written as JSON.

    python -m studies.segmentation.quality --out results/segmentation/quality.json \
        [--checkpoint assets/checkpoints/segmenter] [--scenes 24] [--seed 0] [--threads 2]

The scenes are the benchmark's (test split, all categories, 1-4 objects, 640 x 480, seed stream
--seed as eval.benchmark's), rendered once into the scene cache. Figures: COCO mask AP / AP50 /
AP75 per category over all views (left and right) and over left views; the same for the ground
truth passed through the network resolution (what the resolution alone costs); glass-vs-
background IoU; the share of objects (>= 100 pixels in both views, as the benchmark evaluates)
whose left and right instances form one associated pair; ms per view at --threads torch threads.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import torch

from assets import CATEGORIES
from common.errors import CheckpointError
from envs.segmenter.segmenter import DEFAULT_CHECKPOINT, Segmenter
from studies.segmentation.evaluate import evaluate
from studies.segmentation.report import ap_line, write_json
from studies.segmentation.views import cached_scenes

GOALS = {"AP50_per_category": 90.0, "AP_per_category": 70.0, "association_share": 0.95, "ms_per_view": 100.0}


def goal_check(result: dict) -> dict:
    """Each goal of GOALS against the result: {goal: {"target", "value", "met"}}."""
    ap = result["mask_ap"]
    cats = [c for c in CATEGORIES if ap[c]["objects"]]
    worst50, worst = min(ap[c]["AP50"] for c in cats), min(ap[c]["AP"] for c in cats)
    values = {"AP50_per_category": worst50, "AP_per_category": worst,
              "association_share": result["association"]["share_correct"], "ms_per_view": result["ms_per_view"]["segment"]}
    return {k: {"target": GOALS[k], "value": v, "met": bool(v <= GOALS[k]) if k == "ms_per_view" else bool(v >= GOALS[k])}
            for k, v in values.items()}


def main(argv: list[str] | None = None) -> dict:
    from studies.scene_cache import SceneSource

    p = argparse.ArgumentParser(prog="python -m studies.segmentation.quality", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    p.add_argument("--scenes", type=int, default=24)
    p.add_argument("--seed", type=int, default=0, help="scene seed stream (0: the benchmark's scenes)")
    p.add_argument("--split", default="test", choices=("train", "test"))
    p.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    p.add_argument("--threads", type=int, default=2, help="torch threads (the timing's cores)")
    p.add_argument("--out", type=Path, default=Path("results/segmentation/quality.json"))
    args = p.parse_args(argv)
    if args.scenes < 1 or args.threads < 1:
        p.exit(2, "error: --scenes and --threads must be >= 1\n")
    torch.set_num_threads(args.threads)
    try:
        seg = Segmenter.load(args.checkpoint)
    except CheckpointError as err:
        p.exit(2, f"error: {err}\n")
    source = SceneSource(split=args.split, categories=tuple(CATEGORIES), seed=args.seed, image_size=tuple(args.image_size))
    start = time.perf_counter()
    result = evaluate(seg, cached_scenes(source, args.scenes), tuple(CATEGORIES))
    result = {"command": " ".join(["python -m studies.segmentation.quality", *(sys.argv[1:] if argv is None else argv)]),
              "checkpoint": str(args.checkpoint), "split": args.split, "seed": args.seed,
              "image_size": list(args.image_size), "threads": args.threads,
              "load_average_1min": os.getloadavg()[0], **result, "wall_s": time.perf_counter() - start}
    result["goals"] = goal_check(result)
    write_json(args.out, result)
    print(f"{result['scenes']} {args.split} scenes, {result['views']} views (all views):")
    for name in ("all", *CATEGORIES):
        print(ap_line(name, result["mask_ap"][name]))
    a = result["association"]
    print(f"glass IoU {result['glass_iou']:.3f}; association {100 * a['share_correct']:.1f} % correct of {a['objects']} "
          f"({a['wrong']} wrong, {a['missed']} missed); {result['ms_per_view']['segment']:.0f} ms per view "
          f"({args.threads} threads, load {result['load_average_1min']:.1f}); wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
