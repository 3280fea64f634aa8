"""The paper's Table II for our sensor: depth error on object pixels, raw vs DFNet-completed.

    python -m studies.depth_table --data data/depth_test \
        [--checkpoint assets/checkpoints/dfnet] [--out out/depth_eval.json] [--max-frames N]

Per category (pixels of that category's objects pooled over all test frames) and overall:
RMSE, MAE, REL and δ<1.05/1.10/1.25 from `eval.depth_metrics`, for the raw sensor depth
("Original"; missing readings count as depth 0, as in the paper — and, apart, with missing
readings ignored, with their coverage) and for the completed depth ("Refined"). Evaluated at the
stored resolution (320 x 240). Prints the table and writes JSON.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from tqdm import tqdm

from assets import CATEGORIES
from eval.depth_metrics import DepthStats
from perception.baselines.dfnet.completion import DFNET_CHECKPOINT, DepthCompleter
from perception.baselines.dfnet.shards import load_depth_shard, read_depth_manifest

ROWS = (("original", "raw", "zero"), ("original_valid_only", "raw", "ignore"), ("refined", "completed", "zero"))
"""(row name, which depth, how missing readings count)."""


def evaluate_depth(data: Path, completer: DepthCompleter, max_frames: int | None = None,
                   progress: bool = True) -> dict:
    """{'rows': {row: {category | 'all': metrics}}, 'frames', 'seconds_per_frame', ...}."""
    m = read_depth_manifest(data)
    stats = {row: {c: DepthStats(missing=missing) for c in (*CATEGORIES, "all")} for row, _, missing in ROWS}
    frames, seconds = 0, 0.0
    bar = tqdm(total=min(m.samples, max_frames or m.samples), desc="depth eval", disable=not progress)
    for path, n in m.shards:
        arrays = load_depth_shard(path, n, m.height, m.width, m.max_objects)
        for i in range(n):
            if max_frames is not None and frames >= max_frames:
                break
            start = time.perf_counter()
            depths = {"raw": arrays["raw_depth"][i], "completed": completer.complete_small(arrays["rgb"][i],
                                                                                          arrays["raw_depth"][i])}
            seconds += time.perf_counter() - start
            gt, mask = arrays["gt_depth"][i], arrays["instance_mask"][i]
            for slot, category in enumerate(arrays["category"][i], start=1):
                if category < 0:
                    continue
                sel = mask == slot
                if not sel.any():
                    continue
                for row, which, _ in ROWS:
                    for key in (CATEGORIES[category], "all"):
                        stats[row][key].add(depths[which], gt, sel)
            frames += 1
            bar.update(1)
    bar.close()
    if frames == 0:
        raise ValueError(f"{data}: no frames evaluated")
    return {"data": m.spec(), "checkpoint": str(completer.checkpoint), "frames": frames,
            "seconds_per_frame": seconds / frames,
            "rows": {row: {k: s.metrics() for k, s in per.items()} for row, per in stats.items()}}


def format_table(result: dict) -> str:
    """Table II layout: rows Original / Refined, RMSE and MAE (m) per category, then REL and δ."""
    cats = (*CATEGORIES, "all")
    lines = ["depth on object pixels (m)  " + "  ".join(f"{c:>15s}" for c in cats),
             " " * 28 + "  ".join(f"{'RMSE':>7s} {'MAE':>7s}" for _ in cats)]
    for row in ("original", "refined", "original_valid_only"):
        per = result["rows"][row]
        lines.append(f"{row:28s}" + "  ".join(f"{per[c]['rmse']:7.3f} {per[c]['mae']:7.3f}" for c in cats))
    lines.append("")
    lines.append(f"{'all categories':28s}" + "  ".join(f"{c:>8s}" for c in ("REL", "d<1.05", "d<1.10", "d<1.25",
                                                                            "coverage")))
    for row in ("original", "refined"):
        a = result["rows"][row]["all"]
        lines.append(f"{row:28s}" + "  ".join(
            f"{a[k]:8.3f}" for k in ("rel", "delta_1.05", "delta_1.10", "delta_1.25", "coverage")))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(prog="python -m studies.depth_table", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", type=Path, required=True, help="test-split depth shard directory")
    p.add_argument("--checkpoint", type=Path, default=DFNET_CHECKPOINT)
    p.add_argument("--out", type=Path, default=None, help="JSON file to write")
    p.add_argument("--max-frames", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (1 is fastest on a busy machine)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    result = evaluate_depth(args.data, DepthCompleter(args.checkpoint, args.device), args.max_frames,
                            not args.no_progress)
    print(format_table(result))
    print(f"{result['frames']} frames, {result['seconds_per_frame'] * 1000:.0f} ms per completion")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=2, default=float))
    return result


if __name__ == "__main__":
    main()
