"""The one resumable shard writer: item order, resume after a crash, same data with 1 or 2 processes."""
import json
from functools import partial

import numpy as np
import pytest

from perception.training.shard_writer import ShardJob, shard_name, write_npz, write_shards


class CountingWorker:
    """Item i yields i % 3 records (so some items yield none), each holding its scene index;
    raises on item `fail_at` (a run killed mid-way)."""

    def __init__(self, fail_at: int = -1):
        self.fail_at = fail_at

    def records(self, index: int) -> list[dict]:
        if index == self.fail_at:
            raise RuntimeError(f"crash at item {index}")
        return [{"scene": np.int64(index), "value": np.float32(index * 10 + j)} for j in range(index % 3)]

    def close(self) -> None:
        pass


def write_records(path, records):
    arrays = {k: np.array([r[k] for r in records], dtype) for k, dtype in (("scene", np.int64), ("value", np.float32))}
    write_npz(path, arrays)
    return len(records)


def job(out, fail_at=-1):
    return ShardJob(out, items=7, per_shard=3, make_worker=partial(CountingWorker, fail_at),
                    records=CountingWorker.records, write_shard=write_records, header={"format": "test-v1"})


def contents(out):
    return {p.name: {k: v.tolist() for k, v in np.load(p).items()} for p in sorted(out.glob("shard-*.npz"))}


def test_shards_hold_their_items_in_order_and_the_manifest_lists_them(tmp_path):
    manifest = write_shards(job(tmp_path), progress=False)
    assert [s["scenes"] for s in manifest["shards"]] == [[0, 3], [3, 6], [6, 7]]
    assert [s["samples"] for s in manifest["shards"]] == [3, 3, 0]          # items 1,2 | 4,5 | 6 -> 0
    assert contents(tmp_path)[shard_name(0)]["scene"] == [1, 2, 2]
    assert contents(tmp_path)[shard_name(1)]["value"] == [40.0, 50.0, 51.0]
    stored = json.loads((tmp_path / "manifest.json").read_text())
    assert stored["format"] == "test-v1" and stored["scenes"] == 7 and stored["shards"] == manifest["shards"]


def test_a_crashed_run_keeps_finished_shards_and_a_rerun_gives_the_same_data(tmp_path):
    whole = tmp_path / "whole"
    write_shards(job(whole), progress=False)
    broken = tmp_path / "broken"
    with pytest.raises(RuntimeError, match="crash at item 4"):
        write_shards(job(broken, fail_at=4), progress=False)
    assert [p.name for p in broken.glob("shard-*.npz")] == [shard_name(0)]  # no partial shard, no temp file
    assert [s["file"] for s in json.loads((broken / "manifest.json").read_text())["shards"]] == [shard_name(0)]
    assert sorted(p.name for p in broken.iterdir()) == ["manifest.json", shard_name(0)]
    write_shards(job(broken), progress=False)
    assert contents(broken) == contents(whole)


def test_two_processes_write_the_same_shards_as_one(tmp_path):
    write_shards(job(tmp_path / "one"), workers=1, progress=False)
    write_shards(job(tmp_path / "two"), workers=2, progress=False)
    assert contents(tmp_path / "two") == contents(tmp_path / "one")


def test_bad_sizes_are_refused(tmp_path):
    with pytest.raises(ValueError, match=">= 1"):
        write_shards(ShardJob(tmp_path, 0, 3, CountingWorker, CountingWorker.records, write_records), progress=False)
