"""What a GPU run writes besides the stages' own files: summary.json (rewritten after every stage)
and timings.json (the headline figures gathered from OUT/stages/*.json). Standard library only.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

from common.atomic import atomic_write_text

TIMING_KEYS = ("render_s_per_observation", "render_s_per_view", "train_step_s", "network_ms_per_object")
"""The figures the issue asks for; each is a number, or null when its stage did not get that far."""
OUTPUTS = ("checkpoint/model.pt", "checkpoint/config.json", "train.json", "loss_curve.png", "timings.json",
           "eval/nocs_eval.json", "eval/pose/summary.json")


def write_json(path: Path, data: dict) -> None:
    """Atomic JSON write (a kill never leaves half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(data, indent=1, default=str))


def read_stage(out: Path, name: str) -> dict:
    """OUT/stages/NAME.json, or {} when the stage wrote none."""
    path = out / "stages" / f"{name}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def finish_manifest(data: Path) -> dict | None:
    """After a shard directory's generation was stopped: set the manifest's `scenes` to the scenes
    its finished shards cover (shards finish in order) and mark it; returns the counts, or None
    when no manifest was written."""
    path = data / "manifest.json"
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    covered = max((s["scenes"][1] for s in manifest["shards"]), default=0)
    if manifest.get("scenes") != covered:
        manifest.update(scenes=covered, requested_scenes=manifest.get("scenes"), stopped_at_deadline=True)
        write_json(path, manifest)
    return {"scenes": covered, "shards": len(manifest["shards"]),
            "samples": sum(s["samples"] for s in manifest["shards"])}


def datagen_figures(counts: dict | None, seconds: float) -> dict:
    """Throughput of a shard directory made in `seconds`."""
    if not counts or seconds <= 0:
        return {}
    return {**counts, "seconds": seconds, "scenes_per_s": counts["scenes"] / seconds,
            "samples_per_s": counts["samples"] / seconds}


def collect_timings(out: Path, device: dict, datagen: dict) -> dict:
    """timings.json: the TIMING_KEYS headline figures plus the details they come from."""
    render, bench, train = read_stage(out, "render"), read_stage(out, "train_benchmark"), read_stage(out, "train")
    score, nocs = read_stage(out, "score"), read_stage(out, "nocs_eval")
    step = bench.get("step_benchmark", {})
    return {
        "device": device,
        "render_backend": render.get("backend"),
        "render_s_per_observation": render.get("render_s_per_observation"),
        "render_s_per_view": render.get("render_s_per_view"),
        "render_image": render.get("image"),
        "train_step_s": step.get("step_s_mean"),
        "train_batch_size": step.get("batch_size"),
        "train_config": bench.get("config"),
        "train_step_s_observed": train.get("train_step_s_observed"),
        "network_ms_per_object": score.get("network_ms_per_object"),
        "solver_ms_per_object": score.get("solver_ms_per_object"),
        "network_forward_ms_per_object": nocs.get("forward_ms_per_object"),
        "datagen": datagen,
        "details": {"render": render, "train_benchmark": bench, "train": train, "score": score},
    }


class Summary:
    """OUT/summary.json: mode, plan, environment, deadlines, one entry per stage, outputs present."""

    def __init__(self, out: Path, started: float, header: dict):
        self.out, self.started = out, started
        self.data = {"started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)), **header,
                     "stages": {}, "outputs": {}, "ok": False}

    def update(self, **fields) -> None:
        self.data.update(fields)
        self.write()

    def stage(self, name: str, record: dict) -> None:
        """Record a finished (or skipped) stage and rewrite the file."""
        self.data["stages"][name] = {**record, "ended_s": time.time() - self.started}
        self.write()

    def write(self) -> None:
        self.data["elapsed_s"] = time.time() - self.started
        self.data["outputs"] = {name: (self.out / name).stat().st_size if (self.out / name).is_file() else None
                                for name in OUTPUTS}
        write_json(self.out / "summary.json", self.data)
