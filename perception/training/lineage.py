"""A checkpoint's lineage: every training stage that led to its weights, warm starts included.

    record["lineage"] = earlier_stages(init_record) + [stage_summary(record, batch_size)]

train.json's "lineage" lists the stages oldest first; each names its command, steps x batch,
samples seen, wall time, threads and data (path, samples, scenes, categories and the render
fields of its generator), and the checkpoint it started from. "samples_seen_total" sums the
stages: the learning-curve axis of a warm-started network.
"""
from __future__ import annotations

import json
from pathlib import Path

from perception.training.checkpoint import TRAIN_FILE

DATA_KEYS = ("path", "samples", "scenes", "categories", "seed", "n_shards")
GENERATOR_KEYS = ("spp", "denoise", "width", "height", "num_objects", "crop_size")


def stage_summary(record: dict, batch_size: int | None) -> dict:
    """One stage from a train.json record (its own steps, data and time, not its ancestors')."""
    data = record.get("data") or {}
    generator = data.get("generator") or {}
    summary = {k: data[k] for k in DATA_KEYS if k in data}
    summary.update({k: generator[k] for k in GENERATOR_KEYS if k in generator})
    if data.get("sources"):
        summary["sources"] = [{k: s[k] for k in DATA_KEYS if k in s} for s in data["sources"]]
    return {"command": record.get("command"), "steps": record.get("steps"), "batch_size": batch_size,
            "samples_seen": record.get("samples_seen"), "wall_time_s": record.get("wall_time_s"),
            "threads": record.get("threads"), "device": record.get("device"),
            "init": (record.get("init") or {}).get("from"), "data": summary, "finished": record.get("finished")}


def lineage_of(record: dict) -> list[dict]:
    """Every stage of a checkpoint's record: its "lineage", or (an older record without one) the
    stage the record itself describes."""
    if record.get("lineage"):
        return list(record["lineage"])
    return [stage_summary(record, None)]


def checkpoint_lineage(directory: str | Path) -> list[dict]:
    """The lineage of the checkpoint in `directory`; one stage marked unknown when it has no train.json."""
    path = Path(directory) / TRAIN_FILE
    if not path.is_file():
        return [{"checkpoint": str(directory), "unknown": True, "note": "no train.json: its training is not recorded"}]
    return lineage_of(json.loads(path.read_text()))


def samples_seen_total(lineage: list[dict]) -> int:
    """Training samples over every stage (stages of unknown size count 0)."""
    return sum(int(stage.get("samples_seen") or 0) for stage in lineage)
