"""Each ablation variant's evaluation, run once when its training has finished, kept under OUT/<variant>/.

The variant's estimator alone on Table I's test mugs (split test, mugs, scene seed `seed`, the
first `objects` objects, the env's default rendering, no grasps), on scene renders shared by
every variant (`studies.ablation.cached_scenes`), so a variant costs only its network and solver.
OUT/<variant>/ keeps (committed, small):

- records.jsonl.gz: the benchmark records (docs/design.md §records);
- metrics.json: its APs with bootstrap 95 % intervals over the objects (`studies.ablation.table`);
- eval.json, written last: the evaluation key (budget key, objects, eval seed) and the benchmark
  config. A variant whose eval.json has the current key (and whose records are there) is done:
  it is neither trained nor evaluated again, whether or not its weights are still on this machine.

Every variant is evaluated on the same scenes with the same seeds, so the ground-truth objects
(scene, slot) are the same in every variant's records and the table pairs them.
"""
from __future__ import annotations

import gzip
import json
import shutil
from dataclasses import replace
from pathlib import Path

from assets.cache import cache_dir
from common.atomic import atomic_write, atomic_write_text
from eval.bench.config import BenchmarkConfig
from eval.pose_errors import evaluate
from eval.records import read_records
from studies.ablation.cached_scenes import run_cached
from studies.ablation.table import ablation_table
from studies.ablation.variants import Variant

RECORDS_FILE = "records.jsonl.gz"
METRICS_FILE = "metrics.json"
EVAL_FILE = "eval.json"


def evaluation_key(budget_key: str, objects: int, seed: int) -> dict:
    """What a kept evaluation must match to count as done."""
    return {"budget": budget_key, "objects": int(objects), "eval_seed": int(seed)}


def evaluation_config(variant: Variant, checkpoint: Path, objects: int, seed: int, **scene_fields) -> BenchmarkConfig:
    """Table I's mug split (the same scenes and objects for every variant), `variant` alone;
    `scene_fields` replace BenchmarkConfig fields (smaller scenes in tests)."""
    config = BenchmarkConfig(estimators=(variant.estimator_spec,),
                             estimator_kwargs={variant.estimator_spec: {"checkpoint": str(checkpoint)}},
                             split="test", categories=("mug",), scenes=10000, objects=objects, seed=seed,
                             grasp=False, qualitative=0)
    return replace(config, **scene_fields)


def is_evaluated(kept: Path, key: dict) -> bool:
    """Whether `kept` (OUT/<variant>) holds records evaluated for `key`."""
    try:
        stored = json.loads((kept / EVAL_FILE).read_text())
    except (OSError, ValueError):
        return False
    return stored.get("key") == key and (kept / RECORDS_FILE).is_file()


def kept_records(kept: Path) -> list[dict]:
    """The records of OUT/<variant>."""
    return read_records(kept / RECORDS_FILE)


def variant_metrics(records: list[dict], variant: Variant, n_boot: int) -> dict:
    """{"objects", COLUMN: {ap, lo, hi}} of `variant` alone."""
    result = ablation_table(evaluate(records), [variant], n_boot)
    return {"objects": result["objects"], "n_boot": n_boot, **result["rows"][variant.name]}


def evaluate_variant(variant: Variant, checkpoint: Path, kept: Path, key: dict, n_boot: int = 1000,
                     **scene_fields) -> dict:
    """Evaluate the variant trained into `checkpoint` (resumable, under the cache dir), write
    OUT/<variant>/{records.jsonl.gz, metrics.json, eval.json}; returns its metrics."""
    config = evaluation_config(variant, checkpoint, key["objects"], key["eval_seed"], **scene_fields)
    work = cache_dir("ablation", key["budget"], "eval", f"{variant.name}_{key['objects']}_{key['eval_seed']}")
    records = run_cached(config, work)
    kept.mkdir(parents=True, exist_ok=True)

    def compress(tmp: Path) -> None:
        with open(records, "rb") as src, open(tmp, "wb") as raw, \
                gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as dst:  # same bytes for the same records
            shutil.copyfileobj(src, dst)

    atomic_write(kept / RECORDS_FILE, compress)
    metrics = variant_metrics(kept_records(kept), variant, n_boot)
    atomic_write_text(kept / METRICS_FILE, json.dumps(metrics, indent=1) + "\n")
    raw = json.loads(config.to_json())
    raw.pop("estimator_kwargs")  # the checkpoint path is this machine's cache dir
    atomic_write_text(kept / EVAL_FILE, json.dumps({"key": key, "benchmark": raw}, indent=1) + "\n")
    return metrics
