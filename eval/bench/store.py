"""Resumable storage of a benchmark run: records per scene, committed by a scene marker.

A scene's records are appended to `records.jsonl` (each line flushed to the operating system,
which keeps it through a killed process), and only then is the scene's id appended to `done.txt`. On restart (even after `kill -9`), records of scenes without
a marker — a scene cut short — are removed, and finished scenes are skipped: nothing is lost and
nothing is duplicated.
"""
from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from common.atomic import atomic_write_text, naming
from eval.bench.config import BenchmarkConfig
from eval.bench.environment import environment_fields, run_environment
from eval.bench.lock import OutLock
from eval.records import RecordWriter, drop_incomplete_tail


class RecordStore:
    """The output directory of one run: config.json, records.jsonl, done.txt; held by this run
    (`OutLock`: a second run on it is refused with `OutInUse`) until `close`.

    config.json is written with the first committed scene, so a run that fails before it (a bad
    option, a missing checkpoint) leaves nothing that blocks the corrected rerun. A directory
    whose config.json differs in anything but `scenes` is refused (a run made with the other mask
    source, `masks`, by name); its `scenes` is the largest number of scenes ever asked for, so a
    rerun with fewer scenes does not misdescribe it.
    """

    def __init__(self, out: str | Path, config: BenchmarkConfig):
        self.out = Path(out)
        self.lock = OutLock(self.out)  # before anything is read: another run may be writing
        try:
            self._open(config)
        except BaseException:
            self.lock.release()
            raise

    def close(self) -> None:
        """Release the directory for another run."""
        self.lock.release()

    def _open(self, config: BenchmarkConfig) -> None:
        self.records_path = self.out / "records.jsonl"
        self.done_path = self.out / "done.txt"
        self.config_path = self.out / "config.json"
        self.config = config
        self.stored_scenes = 0
        self._config_written = False
        stored_raw = None
        if self.config_path.exists():
            try:
                stored = BenchmarkConfig.from_json(self.config_path.read_text())
            except (ValueError, TypeError, KeyError) as err:
                raise ValueError(f"{self.config_path} is not a benchmark configuration ({err}); "
                                 "choose another --out") from None
            if stored.masks != config.masks:
                raise ValueError(f"{self.out} holds a run made with masks={stored.masks!r} and this run asks for "
                                 f"masks={config.masks!r}: records of two mask sources cannot be mixed; rerun with "
                                 f"--masks {stored.masks} to resume it, or choose another --out")
            if _resumable(stored) != _resumable(config):
                changed = sorted(k for k, v in _resumable(config).items() if _resumable(stored).get(k) != v)
                raise ValueError(f"{self.out} holds a run with another configuration (differs in "
                                 f"{', '.join(changed)}; see {self.config_path}); resume it with the same options "
                                 "or choose another --out")
            self.stored_scenes = stored.scenes
            stored_raw = json.loads(self.config_path.read_text())
        self.out.mkdir(parents=True, exist_ok=True)
        self.done = self._repair()
        self.environment, changed = environment_fields(stored_raw, run_environment(), len(self.done))
        if changed:
            print(f"warning: {self.out} was run on another machine or libraries (differs in {', '.join(changed)}); "
                  "resuming it here: records are bit-identical only on one machine, across CPUs a few outcomes move "
                  "(docs/benchmark.md §Reproducibility); config.json lists both", file=sys.stderr)

    def write_config(self) -> None:
        """Write config.json (done by `add`; other modes that share the directory call it)."""
        scenes = max(self.stored_scenes, self.config.scenes)
        raw = json.loads(dataclasses.replace(self.config, scenes=scenes).to_json())
        raw.update(self.environment)
        atomic_write_text(self.config_path, json.dumps(raw, indent=1))
        self.stored_scenes, self._config_written = scenes, True

    def _repair(self) -> set[str]:
        """Finished scene ids; drops records of unfinished scenes and any half-written line."""
        done: set[str] = set()
        if self.done_path.exists():
            drop_incomplete_tail(self.done_path)
            done = {line.strip() for line in self.done_path.read_text().splitlines() if line.strip()}
        if self.records_path.exists():
            drop_incomplete_tail(self.records_path)
            lines = self.records_path.read_text().splitlines(keepends=True)
            kept = [line for number, line in enumerate(lines, 1) if _scene_of(line, self.records_path, number) in done]
            if len(kept) != len(lines):
                atomic_write_text(self.records_path, "".join(kept))
        return done

    def evaluated_objects(self) -> int:
        """Ground-truth objects of the finished scenes (each counted once, whatever the estimators)."""
        if not self.records_path.exists():
            return 0
        seen = set()
        with open(self.records_path) as f:
            for line in f:
                record = json.loads(line)
                if record["gt"] is not None:
                    seen.add((record["scene"], record["object"]))
        return len(seen)

    def add(self, scene: str, records: list[dict]) -> None:
        """Commit one scene: its records, then its marker (config.json first, once per run)."""
        if not self._config_written:
            self.write_config()
        with RecordWriter(self.records_path) as writer:
            for record in records:
                writer.write(record)
        try:
            with open(self.done_path, "a") as f:
                f.write(scene + "\n")
        except OSError as err:  # a full disk: the scene's records are dropped on the next start
            raise naming(err, self.done_path) from None
        self.done.add(scene)


def _scene_of(line: str, path: Path, number: int) -> str:
    """The scene id of one records line; ValueError naming the line when it is damaged."""
    try:
        return str(json.loads(line)["scene"])
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{path} line {number} is damaged ({type(err).__name__}); the file was changed by hand "
                         "or by another program: repair or remove it") from None


def _resumable(config: BenchmarkConfig) -> dict:
    """The fields that must match to resume a run (everything but how many scenes or objects)."""
    raw = json.loads(config.to_json())
    raw.pop("scenes")
    raw.pop("objects", None)
    return raw
