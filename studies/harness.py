"""The shared harness of the diagnosis commands: which objects are measured, --objects per
category, the per-category loop over cached scenes, report writing and the number format.

    counts = object_counts(parser, args.objects, args.categories)
    run_categories(args, counts, render, records_of, summarize, report_lines, result, out, title)
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable

import numpy as np

from common.atomic import atomic_write_text
from eval.records import jsonable


def evaluated_objects(obs: dict, info: dict, min_pixels: int) -> list[dict]:
    """The objects seen by at least `min_pixels` first-hit pixels in both views (as the pose evaluation)."""
    right = dict(zip(*np.unique(obs["instance_mask_right"], return_counts=True)))
    return [o for o in info["objects"] if o["pixels"] >= min_pixels and right.get(o["slot"], 0) >= min_pixels]


def skipped_record(o: dict, failures: dict, default: str = "no input") -> dict:
    """The record of an evaluated object `o` the estimator made no input for (why: `failures[slot]`)."""
    return {"category": o["category"], "instance": o["instance"], "slot": o["slot"],
            "skipped": failures.get(o["slot"], default)}


def object_counts(parser: argparse.ArgumentParser, objects: list[int], categories: list[str]) -> list[int]:
    """--objects as one count per category (one count for all, or one each); a parser error otherwise."""
    counts = objects * len(categories) if len(objects) == 1 else objects
    if len(counts) != len(categories) or min(counts) < 1:
        parser.error(f"--objects takes one count >= 1 or one per category ({len(categories)}), got {objects}")
    return counts


def run_categories(args: argparse.Namespace, counts: list[int], render: tuple,
                   records_of: Callable[[dict, dict], list[dict]], summarize: Callable[[list[dict]], dict],
                   report_lines: Callable[[str, dict], list[str]], result: dict, out: Path, title: str) -> dict:
    """The loop of every diagnosis command (`studies.stereopose.diagnose`, `studies.baselines.diagnose_points`,
    `studies.baselines.diagnose_keypose`; options from `scene_cache.add_scene_arguments`): for each
    of args.categories, env scenes of that category alone (or, with args.scenes 'mixed', scenes of
    every category, as the benchmark draws them; `scene_cache.SCENE_KINDS`) from the scene cache
    (ground-truth maps rendered, so all diagnoses share one cache), records_of(obs, info) per scene
    (info's 'objects' only those of the category) (the skipped
    objects marked 'skipped') up to its count of `counts`, summarised and printed; then `result`
    (with 'categories' and 'wall_s'; 'checkpoint' named in the header) written to `out` as JSON
    and markdown."""
    from studies.scene_cache import SceneSource, only_category, scene_categories, scene_records

    start = time.perf_counter()
    result["categories"], lines = {}, []
    kind = getattr(args, "scenes", "single")
    result["scenes"] = kind
    for category, n in zip(args.categories, counts):
        source = SceneSource(args.split, scene_categories(kind, category), args.seed, tuple(args.image_size),
                             args.spp, ground_truth_maps=True, render=render)
        records, settings = scene_records(source, n, args.max_scenes,
                                          lambda obs, info, c=category: records_of(obs, only_category(info, c)))
        measured = [r for r in records if "skipped" not in r]
        summary = {**summarize(measured), "skipped": len(records) - len(measured)}
        result["categories"][category] = {"summary": summary, "render": settings, "records": records}
        category_lines = report_lines(category, summary)
        lines += category_lines
        print("\n".join(category_lines), flush=True)
    result["wall_s"] = time.perf_counter() - start
    render_config = json.dumps(next(iter(result["categories"].values()))["render"]["render_config"])
    write_report(out, result, title, f"Checkpoint `{result['checkpoint']}`; render settings: `{render_config}`",
                 lines)
    return result


def write_report(out: Path, result: dict, title: str, header: str, lines: list[str]) -> None:
    """result as JSON at `out`, and the printed lines under `title` and `header` at out with .md."""
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, json.dumps(jsonable(result), indent=1) + "\n")
    atomic_write_text(out.with_suffix(".md"), f"# {title}\n\n`{result['command']}`\n\n{header}\n\n```\n"
                      + "\n".join(lines) + "\n```\n")
    print(f"wrote {out} and {out.with_suffix('.md')} ({result['wall_s']:.0f} s)")


def write_validation(out: Path, result: dict, markdown: str) -> None:
    """A validation command's result as out/validation.json and its table as out/validation.md."""
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "validation.json", json.dumps(jsonable(result), indent=1) + "\n")
    atomic_write_text(out / "validation.md", markdown)
    print(f"wrote {out}/validation.json and validation.md")


def fmt(v, digits: int = 3) -> str:
    """A figure with `digits` decimals, '-' for None."""
    return "-" if v is None else f"{v:.{digits}f}"
