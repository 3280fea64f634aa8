"""Choose StereoPose's pose score and solver thresholds on validation scenes (docs/decisions.md).

    python -m studies.stereopose.validate --split train --categories bottle cup mug --objects 100 \
        --grid max_rescale=0.2,0.3,0.5,1.0 [--grid FIELD=V1,V2 ...] [--seed 130013] \
        [--scenes single|mixed] [--out results/stereopose_validation] [--checkpoint DIR] [--threads 1]

Validation scenes are env scenes of *train-split instances* (never test) from the seed stream
`scene_cache.VALIDATION_SEED`, not the training crops' stream; one env per category (--scenes
single, scenes of that category alone) or scenes drawn as the benchmark draws them (--scenes
mixed: every category, 1-4 objects, of which the category's objects are measured), scenes in
order until --objects objects with >= --min-pixels first-hit pixels in both views. Renders are
cached (scene_cache) and made as the checkpoint was trained (its render_settings.json; --render-as
env for the env's defaults; --spp / --render override), the network runs once per scene, and
every grid point (the Cartesian product of the --grid values, the current defaults included)
re-solves every object.

Per grid point and pose score (`pose_score.SCORES`): AP of the Table I columns (3D25, 3D50,
10deg5cm, 10deg10cm; eval.ap, per category, then the mean over categories) and the recall at
10deg5cm (the AP a perfect ranking would reach), and the predicted extents over the true ones
per axis (median, q10; x is a mug's handle axis). Choices, in this order:
1. the score: at the default thresholds, the one with the smallest mean recall - AP gap at 10deg5cm;
2. the thresholds: with that score, by the mean over categories and Table I columns: of the grid
   points within --tolerance (1.0) AP points of the best, the one changing the fewest defaults.
Printed, and written to OUT/validation.json and OUT/validation.md with the render settings.
"""
from __future__ import annotations

import argparse
import itertools
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np

from assets import CATEGORIES, SYMMETRIC
from perception.stereopose.pose_score import SCORES, pose_score
from perception.stereopose.solver_types import PoseSolution, SolverConfig
from studies.harness import evaluated_objects, write_validation
from studies.scene_cache import add_validation_arguments, check_validation_arguments
from studies.stereopose.overrides import parse_overrides

COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm")


def parse_grid(items: list[str]) -> dict[str, list]:
    """['field=v1,v2', ...] -> {field: [v1, v2]} (JSON values); ValueError for unknown fields or no values."""
    grid = {}
    for item in items:
        name, sep, text = item.partition("=")
        values = [v for v in text.split(",") if v.strip()]
        if not sep or not values:
            raise ValueError(f"--grid {item!r} must be FIELD=V1,V2,...")
        grid[name] = [parse_overrides([f"{name}={v.strip()}"])[name] for v in values]
    return grid


def grid_points(grid: dict[str, list], default: SolverConfig) -> list[dict]:
    """Every combination of the grid values (the defaults added to each field's list), as override dicts."""
    names = sorted(grid)
    axes = [sorted({_like(v, getattr(default, n)) for v in grid[n]} | {getattr(default, n)},
                   key=lambda v: (str(type(v)), v)) for n in names]
    return [dict(zip(names, combo)) for combo in itertools.product(*axes)]


def _like(value, default):
    """`value` as a float where the default is a float (so 5 and 5.0 are one grid value)."""
    if isinstance(default, float) and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def point_name(point: dict) -> str:
    return ",".join(f"{k}={v}" for k, v in sorted(point.items())) or "default"


def solve_record(result, o: dict, iou_fn) -> dict:
    """Errors and score signals of one solve against the object's truth."""
    from eval.rotation import rotation_error_deg, translation_error_cm

    if not isinstance(result, PoseSolution):
        return {"solved": False, "reason": result.reason.split(":")[0]}
    symmetric = bool(SYMMETRIC[o["category"]] or not o["handle_visible"])
    rot = float(rotation_error_deg(o["R"], result.R, symmetric))
    trans = float(translation_error_cm(o["t"], result.t))
    signals = {k: result.info[k] for k in ("pnp_inlier_ratio", "left_inlier_ratio", "right_inlier_ratio",
                                           "triangulation_inlier_ratio", "axis_agreement", "yaw_confidence")
               if k in result.info}
    signals["rescale"] = result.info.get("rescale")
    return {"solved": True, "rot_deg": rot, "trans_cm": trans, "solver_score": float(result.score),
            "iou3d": float(iou_fn(o["R"], o["t"], o["extents"], result.R, result.t, result.extents, symmetric)),
            "extents_ratio": (np.asarray(result.extents, float) / np.asarray(o["extents"], float)).tolist(),
            "signals": signals}


def ranking_score(row: dict, score: str) -> float:
    """Pose score `score` of a solved row from its signals; the solver's own score where the mode
    measures none of them (umeyama mode scores by its inlier ratio)."""
    try:
        return pose_score(row["signals"], score)
    except KeyError:
        return float(row["solver_score"])


def ap_table(rows: list[dict], score: str, rank=ranking_score) -> dict:
    """Per category and mean: AP (percent) of COLUMNS ranked by rank(row, score), recall at
    10deg5cm, objects. Rows: category, solved and, when solved, iou3d, rot_deg, trans_cm."""
    from eval.ap import average_precision

    out: dict = {}
    for category in sorted({r["category"] for r in rows}, key=CATEGORIES.index):
        sel = [r for r in rows if r["category"] == category]
        solved = [r for r in sel if r["solved"]]
        scores = [rank(r, score) for r in solved]
        tp = {"3D25": [r["iou3d"] >= 0.25 for r in solved], "3D50": [r["iou3d"] >= 0.5 for r in solved],
              "10deg5cm": [r["rot_deg"] <= 10 and r["trans_cm"] <= 5 for r in solved],
              "10deg10cm": [r["rot_deg"] <= 10 and r["trans_cm"] <= 10 for r in solved]}
        entry = {c: 100 * average_precision(scores, tp[c], len(sel)) for c in COLUMNS}
        entry["recall_10deg5cm"] = 100 * sum(tp["10deg5cm"]) / len(sel)
        entry["gap_10deg5cm"] = entry["recall_10deg5cm"] - entry["10deg5cm"]
        entry["extents_ratio"] = extents_ratio_figures(solved)
        entry.update(objects=len(sel), solved=len(solved))
        out[category] = entry
    cats = list(out)
    out["mean"] = {k: float(np.mean([out[c][k] for c in cats])) for k in (*COLUMNS, "recall_10deg5cm", "gap_10deg5cm")}
    out["mean"]["table_mean"] = float(np.mean([out["mean"][c] for c in COLUMNS]))
    return out


def extents_ratio_figures(solved: list[dict]) -> dict:
    """Predicted over true extents per axis of the solved rows that carry 'extents_ratio': {axis: {median, q10}}."""
    ratios = np.array([r["extents_ratio"] for r in solved if "extents_ratio" in r], float).reshape(-1, 3)
    if not len(ratios):
        return {a: {"median": None, "q10": None} for a in "xyz"}
    return {a: {"median": float(np.median(ratios[:, i])), "q10": float(np.quantile(ratios[:, i], 0.1))}
            for i, a in enumerate("xyz")}


def changed_fields(point: str, default_point: str) -> int:
    """How many FIELD=VALUE pairs of grid point `point` differ from the default point."""
    a, b = dict(x.split("=") for x in point.split(",")), dict(x.split("=") for x in default_point.split(","))
    return sum(a[k] != b.get(k) for k in a)


def choose(tables: dict[str, dict[str, dict]], default_point: str, default_score: str,
           tolerance: float = 1.0) -> tuple[str, str]:
    """(score, grid point): the score with the smallest mean 10deg5cm gap at the default point
    (ties keep the default score); then, under that score, among the grid points whose table mean
    is within `tolerance` AP points of the best, the one that changes the fewest fields from the
    defaults (then the higher mean), so validation noise alone does not move a default."""
    at_default = tables[default_point]
    score = min(SCORES, key=lambda s: (round(at_default[s]["mean"]["gap_10deg5cm"], 6), s != default_score))
    means = {p: tables[p][score]["mean"]["table_mean"] for p in tables}
    near = [p for p in tables if means[p] >= max(means.values()) - tolerance]
    point = min(near, key=lambda p: (changed_fields(p, default_point), -means[p]))
    return score, point


def collect(estimator, category: str, objects: int, seed: int, image_size, spp, min_pixels: int,
            points: list[dict], max_scenes: int, render: tuple = (),
            kind: str = "single") -> tuple[dict[str, list[dict]], dict]:
    """Per grid point, one record per validation object of `category` in scenes of `kind`
    (scene_cache.SCENE_KINDS); and the render settings. Scenes are cached with their ground-truth
    maps, so the diagnosis reads the same renders."""
    from eval.iou import iou_3d
    from studies.scene_cache import SceneSource, only_category, scan_scenes, scene_categories
    from perception import Observation

    def iou_fn(Rg, tg, eg, Rp, tp, ep, sym):
        return iou_3d(Rg[None], tg[None], eg[None], Rp[None], tp[None], ep[None], symmetric=np.array([sym]))[0]

    configs = {point_name(p): replace(estimator.solver_config, score_signals=True, **p) for p in points}
    out: dict[str, list[dict]] = {name: [] for name in configs}
    count = 0

    def per_scene(index: int, obs_dict: dict, info: dict) -> int:
        nonlocal count
        obs = Observation.from_dict(obs_dict)
        net = estimator.run_network(obs)
        by_slot = {c.slot: b for b, c in enumerate(net.crops)}
        before = count
        for o in evaluated_objects(obs_dict, only_category(info, category), min_pixels):
            if count >= objects:
                break
            count += 1
            base = {"category": category, "scene": index, "slot": o["slot"], "instance": o["instance"]}
            if o["slot"] not in by_slot:
                for name in configs:
                    out[name].append({**base, "solved": False, "reason": net.failures.get(o["slot"], "no crop")})
                continue
            for name, config in configs.items():
                result = estimator.solve_crop(obs, net, by_slot[o["slot"]], config)
                out[name].append({**base, **solve_record(result, o, iou_fn)})
        return count - before

    source = SceneSource("train", scene_categories(kind, category), seed, tuple(image_size), spp,
                         ground_truth_maps=True, render=render)
    settings = scan_scenes(source, objects, max_scenes, per_scene)
    return out, settings


def markdown(tables: dict, score: str, point: str, default_point: str, default_score: str) -> str:
    lines = ["# StereoPose validation (train-split instances, validation scene seeds)", "",
             f"Chosen score: `{score}` (was `{default_score}`); chosen thresholds: `{point}` "
             f"(default `{default_point}`).", "", "## Scores at the default thresholds (mean over categories; AP in %)",
             "", "| score | " + " | ".join(COLUMNS) + " | recall 10deg5cm | gap 10deg5cm |",
             "|---" * (len(COLUMNS) + 3) + "|"]
    for s, t in tables[default_point].items():
        m = t["mean"]
        lines.append(f"| {s} | " + " | ".join(f"{m[c]:.1f}" for c in COLUMNS)
                     + f" | {m['recall_10deg5cm']:.1f} | {m['gap_10deg5cm']:.1f} |")
    lines += ["", f"## Grid with score `{score}` (per category: AP 10deg5cm / recall 10deg5cm / 3D25)", "",
              "| grid point | table mean | " + " | ".join(c for c in tables[point][score] if c != "mean") + " |",
              "|---" * (2 + len(tables[point][score]) - 1) + "|"]
    for p, t in tables.items():
        row = t[score]
        cells = [f"{row[c]['10deg5cm']:.1f} / {row[c]['recall_10deg5cm']:.1f} / {row[c]['3D25']:.1f}"
                 for c in row if c != "mean"]
        lines.append(f"| {p} | {row['mean']['table_mean']:.1f} | " + " | ".join(cells) + " |")
    categories = [c for c in tables[point][score] if c != "mean"]
    lines += ["", f"## Grid with score `{score}` (per category: AP 3D50 / AP 10deg10cm / predicted over true "
              "x extent, median (q10))", "", "| grid point | " + " | ".join(categories) + " |",
              "|---" * (1 + len(categories)) + "|"]
    for p, t in tables.items():
        row = t[score]
        cells = []
        for c in categories:
            x = row[c].get("extents_ratio", {}).get("x", {})
            ratio = "-" if x.get("median") is None else f"{x['median']:.2f} ({x['q10']:.2f})"
            cells.append(f"{row[c]['3D50']:.1f} / {row[c]['10deg10cm']:.1f} / {ratio}")
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m studies.stereopose.validate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    add_validation_arguments(parser)
    parser.add_argument("--grid", action="append", default=[], metavar="FIELD=V1,V2,...")
    parser.add_argument("--checkpoint", default=None)
    parser.add_argument("--tolerance", type=float, default=1.0,
                        help="AP points within which a grid point counts as good as the best (see the choice)")
    parser.add_argument("--out", type=Path, default=Path("results/stereopose_validation"))
    args = parser.parse_args(argv)
    check_validation_arguments(parser, args)
    try:
        grid = parse_grid(args.grid)
    except ValueError as err:
        parser.error(str(err))
    import drjit
    import torch

    from studies.scene_cache import render_choice
    from perception.stereopose.estimator import StereoPoseEstimator

    torch.set_num_threads(args.threads)
    drjit.set_thread_count(args.threads)
    estimator = StereoPoseEstimator(args.checkpoint, device=args.device)
    args.spp, render_overrides = render_choice(estimator.checkpoint, args.spp, args.render,
                                               args.render_as == "trained")
    default = estimator.solver_config
    points = grid_points(grid, default)
    default_point = point_name({k: getattr(default, k) for k in grid})
    assert default_point in {point_name(p) for p in points}, default_point
    start = time.perf_counter()
    rows: dict[str, list[dict]] = {point_name(p): [] for p in points}
    render = {}
    for category in args.categories:
        part, render[category] = collect(estimator, category, args.objects, args.seed, args.image_size, args.spp,
                                         args.min_pixels, points, args.max_scenes, render_overrides, args.scenes)
        for name, records in part.items():
            rows[name] += records
        print(f"{category}: {len(part[default_point])} objects from {render[category]['scenes']} scenes "
              f"({time.perf_counter() - start:.0f} s)", flush=True)
    tables = {p: {s: ap_table(r, s) for s in SCORES} for p, r in rows.items()}
    score, point = choose(tables, default_point, default.score, args.tolerance)
    md = markdown(tables, score, point, default_point, default.score)
    print(md)
    print(f"chosen score: {score} (default {default.score}); chosen thresholds: {point} (default {default_point})")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {"command": "python -m studies.stereopose.validate " + " ".join(argv if argv is not None else sys.argv[1:]),
              "checkpoint": str(estimator.checkpoint), "seed": args.seed, "scenes": args.scenes,
              "objects_per_category": args.objects,
              "solver_default": asdict(default), "grid": grid, "tolerance": args.tolerance,
              "chosen": {"score": score, "point": point},
              "default": {"score": default.score, "point": default_point}, "tables": tables, "render": render,
              "records": rows, "wall_s": time.perf_counter() - start}
    write_validation(args.out, result, md)
    return result


if __name__ == "__main__":
    main()
