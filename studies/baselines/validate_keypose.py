"""Choose KeyPose's pose score on validation scenes of train instances (never test).

    python -m studies.baselines.validate_keypose --split train --categories bottle cup mug --objects 100 \
        [--seed 130013] [--checkpoint assets/checkpoints/keypose] [--threads 1] \
        [--out results/keypose_validation]

The scenes are StereoPose's validation scenes (`studies.stereopose.validate`: train-split
instances, seed stream `scene_cache.VALIDATION_SEED`, one category at a time, cached, rendered as
the checkpoint was trained), so both estimators' scores are chosen on the same objects. KeyPose
runs once per scene; every candidate of `keypose_score.KEYPOSE_SCORES` ranks the same poses.
Per score: AP of Table I's columns per category and their mean, and the recall at 10deg5cm (what a
perfect ranking reaches). The choice is StereoPose's rule: the smallest mean recall - AP gap at
10deg5cm (ties keep the current default). Printed, and written to OUT/validation.json (every
record) and OUT/validation.md.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


from studies.harness import write_validation
from studies.scene_cache import add_validation_arguments, check_validation_arguments
from studies.stereopose.validate import COLUMNS, ap_table
from perception.baselines.keypose.score import KEYPOSE_SCORES, keypose_score


def rank(row: dict, score: str) -> float:
    return keypose_score(row["signals"], score)


def choose(tables: dict[str, dict], default: str) -> str:
    """The score with the smallest mean 10deg5cm recall - AP gap (ties: the default, then the order)."""
    return min(KEYPOSE_SCORES, key=lambda s: (round(tables[s]["mean"]["gap_10deg5cm"], 6), s != default,
                                              KEYPOSE_SCORES.index(s)))


def collect(estimator, category: str, objects: int, seed: int, image_size, spp, min_pixels: int, max_scenes: int,
            render: tuple = ()) -> tuple[list[dict], dict]:
    """(one record per validation object of `category`, render settings)."""
    from assets import SYMMETRIC
    from studies.baselines.diagnose_points_object import pose_figures
    from studies.harness import evaluated_objects
    from studies.scene_cache import SceneSource, scene_records
    from perception import Observation

    def records_of(obs_dict: dict, info: dict) -> list[dict]:
        estimator.last_failures = {}
        estimates = {e.slot: e for e in estimator.estimate(Observation.from_dict(obs_dict))}
        rows = []
        for o in evaluated_objects(obs_dict, info, min_pixels):
            base = {"category": category, "slot": o["slot"], "instance": o["instance"]}
            e = estimates.get(o["slot"])
            if e is None:
                rows.append({**base, "solved": False, "reason": estimator.last_failures.get(o["slot"], "no estimate")})
                continue
            symmetric = bool(SYMMETRIC[category] or not o["handle_visible"])
            rows.append({**base, **pose_figures(e.R, e.t, e.extents, e.extras["scale"], o, symmetric),
                         "signals": e.extras["signals"]})
        return rows

    return scene_records(SceneSource("train", (category,), seed, tuple(image_size), spp, render=render),
                         objects, max_scenes, records_of)


def markdown(tables: dict, chosen: str, default: str) -> str:
    lines = ["# KeyPose validation (train-split instances, validation scene seeds)", "",
             f"Chosen score: `{chosen}` (was `{default}`).", "", "AP in % (mean over categories; per category: "
             "AP 10deg5cm / recall 10deg5cm)", "",
             "| score | " + " | ".join(COLUMNS) + " | recall 10deg5cm | gap 10deg5cm | per category |",
             "|---" * (len(COLUMNS) + 4) + "|"]
    for s, t in tables.items():
        m = t["mean"]
        cats = ", ".join(f"{c} {t[c]['10deg5cm']:.1f} / {t[c]['recall_10deg5cm']:.1f}" for c in t if c != "mean")
        lines.append(f"| {s} | " + " | ".join(f"{m[c]:.1f}" for c in COLUMNS)
                     + f" | {m['recall_10deg5cm']:.1f} | {m['gap_10deg5cm']:.1f} | {cats} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.baselines.validate_keypose", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_validation_arguments(parser)
    parser.add_argument("--checkpoint", type=Path, default=None, help="default: the shipped KeyPose checkpoint")
    parser.add_argument("--out", type=Path, default=Path("results/keypose_validation"))
    args = parser.parse_args(argv)
    check_validation_arguments(parser, args)
    import drjit
    import torch

    from studies.scene_cache import render_choice
    from perception.baselines.keypose.estimator import DEFAULT_SCORE, KEYPOSE_CHECKPOINT, KeyPoseEstimator

    torch.set_num_threads(args.threads)
    drjit.set_thread_count(args.threads)
    checkpoint = args.checkpoint or KEYPOSE_CHECKPOINT
    estimator = KeyPoseEstimator(checkpoint, device=args.device)
    args.spp, render_overrides = render_choice(checkpoint, args.spp, args.render, args.render_as == "trained")
    start = time.perf_counter()
    rows, render = [], {}
    for category in args.categories:
        part, render[category] = collect(estimator, category, args.objects, args.seed, args.image_size, args.spp,
                                         args.min_pixels, args.max_scenes, render_overrides)
        rows += part
        print(f"{category}: {len(part)} objects from {render[category]['scenes']} scenes "
              f"({time.perf_counter() - start:.0f} s)", flush=True)
    tables = {s: ap_table(rows, s, rank) for s in KEYPOSE_SCORES}
    chosen = choose(tables, DEFAULT_SCORE)
    md = markdown(tables, chosen, DEFAULT_SCORE)
    print(md)
    print(f"chosen score: {chosen} (default {DEFAULT_SCORE})")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"command": "python -m studies.baselines.validate_keypose " + " ".join(argv if argv is not None
                                                                                else sys.argv[1:]),
              "checkpoint": str(checkpoint), "seed": args.seed, "objects_per_category": args.objects,
              "chosen": chosen, "default": DEFAULT_SCORE, "tables": tables, "render": render,
              "records": rows, "wall_s": time.perf_counter() - start}
    write_validation(args.out, result, md)
    return result


if __name__ == "__main__":
    main()
