"""Render StereoPose training/evaluation data into `stereopose-shards-v1` shards.

    python -m perception.datagen --split train --categories bottle cup mug --scenes 2000 \
        --out data/stereopose_train --workers 2

Scene i is a pure function of (--seed, i); shard k holds the samples of scenes
[k * scenes_per_shard, (k + 1) * scenes_per_shard). Shards are written atomically, so an
interrupted run resumes where it stopped (finished shards are skipped) and gives the same data.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from assets import CATEGORIES
from perception.stereopose.datagen import DatagenConfig, SceneWorker, config_record, stack_samples
from perception.stereopose.shards import FORMAT, SHARD_FIELDS

_worker: SceneWorker | None = None


def _init(config: DatagenConfig, backend: str | None, threads: int) -> None:
    global _worker
    import drjit

    drjit.set_thread_count(threads)
    _worker = SceneWorker(config, backend)


def _scene(index: int) -> tuple[int, list[dict]]:
    return index, _worker.scene(index)


def shard_name(k: int) -> str:
    return f"shard-{k:05d}.npz"


def empty_shard(crop_size: int) -> dict[str, np.ndarray]:
    """Zero-sample arrays of every field (a shard whose scenes yielded no object)."""
    dims = {"n": 0, "S": crop_size}
    fields = dict(SHARD_FIELDS, left_depth=(("n", "S", "S"), "float32"))
    return {k: np.zeros([dims[d] if d in dims else int(d) for d in shape], dtype)
            for k, (shape, dtype) in fields.items()}


def write_shard(path: Path, samples: list[dict], crop_size: int) -> int:
    """Write samples atomically (tmp file + rename); returns the sample count."""
    arrays = stack_samples(samples) if samples else empty_shard(crop_size)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, path)
    return len(samples)


def write_manifest(out: Path, config: DatagenConfig, scenes: int, shard_counts: dict[int, int]) -> dict:
    per = config.scenes_per_shard
    manifest = {"format": FORMAT, "crop_size": config.crop_size, "split": config.split,
                "categories": list(config.categories), "seed": config.seed, "scenes": scenes,
                "generator": config_record(config),
                "shards": [{"file": shard_name(k), "samples": shard_counts[k],
                            "scenes": [k * per, min((k + 1) * per, scenes)]} for k in sorted(shard_counts)]}
    tmp = out / "manifest.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, out / "manifest.json")
    return manifest


def generate(config: DatagenConfig, scenes: int, out: Path, workers: int = 1, backend: str | None = None) -> dict:
    """Render `scenes` scenes into shards under `out`, skipping finished shards; returns the manifest."""
    out.mkdir(parents=True, exist_ok=True)
    per = config.scenes_per_shard
    n_shards = (scenes + per - 1) // per
    counts: dict[int, int] = {}
    todo = []
    for k in range(n_shards):
        path = out / shard_name(k)
        if path.exists():
            with np.load(path) as z:
                counts[k] = int(z["scene"].shape[0])
        else:
            todo += list(range(k * per, min((k + 1) * per, scenes)))
    pending: dict[int, list[dict]] = {}
    done_scenes: dict[int, int] = {}
    threads = max(1, (os.cpu_count() or 1) // max(workers, 1))
    bar = tqdm(total=len(todo), desc=f"datagen {config.split}", unit="scene")
    start = time.perf_counter()
    pool = (mp.get_context("spawn").Pool(workers, initializer=_init, initargs=(config, backend, threads))
            if workers > 1 else _Inline(config, backend, threads))
    with pool:
        for index, samples in pool.imap(_scene, todo):
            k = index // per
            pending.setdefault(k, []).extend(samples)
            done_scenes[k] = done_scenes.get(k, 0) + 1
            bar.update(1)
            bar.set_postfix(samples=sum(counts.values()) + sum(len(v) for v in pending.values()))
            if done_scenes[k] == min((k + 1) * per, scenes) - k * per:
                ordered = sorted(pending.pop(k), key=lambda s: (int(s["scene"]), int(s["slot"])))
                counts[k] = write_shard(out / shard_name(k), ordered, config.crop_size)
                write_manifest(out, config, scenes, counts)
    bar.close()
    manifest = write_manifest(out, config, scenes, counts)
    manifest["seconds"] = time.perf_counter() - start
    return manifest


class _Inline:
    """A single-process stand-in for a Pool (same initialiser, same order)."""

    def __init__(self, config, backend, threads):
        _init(config, backend, threads)

    def imap(self, fn, items):
        return map(fn, items)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        _worker.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="train", choices=("train", "test"))
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    parser.add_argument("--scenes", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--crop-size", type=int, default=DatagenConfig.crop_size)
    parser.add_argument("--spp", type=int, default=DatagenConfig.spp)
    parser.add_argument("--objects", type=int, nargs=2, default=DatagenConfig.num_objects, metavar=("MIN", "MAX"))
    parser.add_argument("--scenes-per-shard", type=int, default=DatagenConfig.scenes_per_shard)
    parser.add_argument("--backend", default=None)
    args = parser.parse_args(argv)
    config = DatagenConfig(split=args.split, categories=tuple(args.categories), seed=args.seed,
                           crop_size=args.crop_size, spp=args.spp, num_objects=tuple(args.objects),
                           scenes_per_shard=args.scenes_per_shard)
    manifest = generate(config, args.scenes, args.out, args.workers, args.backend)
    samples = sum(s["samples"] for s in manifest["shards"])
    print(f"{samples} samples from {args.scenes} scenes in {len(manifest['shards'])} shards under {args.out} "
          f"({manifest['seconds']:.0f} s this run)")


if __name__ == "__main__":
    main()
