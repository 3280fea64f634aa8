"""What the rivals' diagnosis commands share: the per-category loop.

`eval.baselines.diagnose_points` (SPD, SGPA) and `eval.baselines.diagnose_keypose` (options:
`scene_cache.add_scene_arguments`) take env scenes
of one category at a time from the diagnosis scene cache (`eval.stereopose.scene_cache`, ground-truth
maps rendered, so all diagnoses share one cache), measure objects until a count per category, then
summarise, print and write one report.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Callable

from eval.stereopose.diagnose import write_report


def run_categories(args: argparse.Namespace, counts: list[int], render: tuple,
                   records_of: Callable[[dict, dict], list[dict]], summarize: Callable[[list[dict]], dict],
                   report_lines: Callable[[str, dict], list[str]], result: dict, out: Path, title: str,
                   checkpoint) -> dict:
    """For each of args.categories: the records records_of(obs, info) gives (skipped ones marked
    'skipped') up to its count (`object_counts` of --objects), summarised and printed; then `result` (with 'categories'
    and 'wall_s') written to `out` as JSON and markdown."""
    from eval.stereopose.scene_cache import SceneSource, scene_records

    start = time.perf_counter()
    result["categories"], lines = {}, []
    for category, n in zip(args.categories, counts):
        source = SceneSource(args.split, (category,), args.seed, tuple(args.image_size), args.spp,
                             ground_truth_maps=True, render=render)
        records, settings = scene_records(source, n, args.max_scenes, records_of)
        measured = [r for r in records if "skipped" not in r]
        summary = {**summarize(measured), "skipped": len(records) - len(measured)}
        result["categories"][category] = {"summary": summary, "render": settings, "records": records}
        category_lines = report_lines(category, summary)
        lines += category_lines
        print("\n".join(category_lines), flush=True)
    result["wall_s"] = time.perf_counter() - start
    render_config = json.dumps(next(iter(result["categories"].values()))["render"]["render_config"])
    write_report(out, result, title, f"Checkpoint `{checkpoint}`; render settings: `{render_config}`", lines)
    return result
