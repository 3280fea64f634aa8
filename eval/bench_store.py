"""Resumable storage of a benchmark run: records per scene, committed by a scene marker.

A scene's records are appended to `records.jsonl` (each line flushed to the operating system,
which keeps it through a killed process), and only then is the scene's id appended to `done.txt`. On restart (even after `kill -9`), records of scenes without
a marker — a scene cut short — are removed, and finished scenes are skipped: nothing is lost and
nothing is duplicated.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

from eval.bench_config import BenchmarkConfig
from eval.records import RecordWriter, drop_incomplete_tail


class RecordStore:
    """The output directory of one run: config.json, records.jsonl, done.txt."""

    def __init__(self, out: str | Path, config: BenchmarkConfig):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.records_path = self.out / "records.jsonl"
        self.done_path = self.out / "done.txt"
        config_path = self.out / "config.json"
        if config_path.exists():
            stored = BenchmarkConfig.from_json(config_path.read_text())
            if _resumable(stored) != _resumable(config):
                raise ValueError(f"{self.out} holds a run with another configuration ({config_path}); "
                                 "resume it with the same options or choose another --out")
        config_path.write_text(json.dumps(json.loads(config.to_json()), indent=1))
        self.done = self._repair()

    def _repair(self) -> set[str]:
        """Finished scene ids; drops records of unfinished scenes and any half-written line."""
        done: set[str] = set()
        if self.done_path.exists():
            drop_incomplete_tail(self.done_path)
            done = {line.strip() for line in self.done_path.read_text().splitlines() if line.strip()}
        if self.records_path.exists():
            drop_incomplete_tail(self.records_path)
            lines = self.records_path.read_text().splitlines(keepends=True)
            kept = [line for line in lines if str(json.loads(line)["scene"]) in done]
            if len(kept) != len(lines):
                tmp = self.records_path.with_suffix(".tmp")
                tmp.write_text("".join(kept))
                os.replace(tmp, self.records_path)
        return done

    def add(self, scene: str, records: list[dict]) -> None:
        """Commit one scene: its records, then its marker."""
        with RecordWriter(self.records_path) as writer:
            for record in records:
                writer.write(record)
        with open(self.done_path, "a") as f:
            f.write(scene + "\n")
        self.done.add(scene)


def _resumable(config: BenchmarkConfig) -> dict:
    """The fields that must match to resume a run (everything but the number of scenes)."""
    raw = json.loads(config.to_json())
    raw.pop("scenes")
    return raw
