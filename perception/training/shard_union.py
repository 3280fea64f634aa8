"""One training set from several shard directories: a manifest that lists their shards in place.

    python -m perception.training.shard_union --out data/stereopose_all data/stereopose_v3 data/stereopose_bench_like

Training data grow over time (more scenes, other scene samplers), and every training command
reads one directory. The union directory holds only a manifest.json: its "shards" point at the
sources' files by relative path (nothing is copied), its header is what the sources share, and
"sources" keeps each source's full header (its generator record, scene count, path), which the
training record (train.json "data") carries along.

The sources must have the same format and render alike: every header field but the categories,
seed, scene count and generator must agree, and so must the generator's render fields
(`RENDER_FIELDS`); categories are merged in order of appearance.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from common.atomic import atomic_write_text
from perception.training.shard_format import MANIFEST_FILE

RENDER_FIELDS = ("width", "height", "fx", "spp", "denoise", "crop_size")
"""Generator fields that decide what the network sees; sources must agree on each they set."""
PER_SOURCE = ("categories", "seed", "scenes", "generator", "shards", "seconds", "sources")
"""Header fields that may differ between sources (kept under "sources")."""


def read_source(root: Path) -> dict:
    """A source's parsed manifest.json; FileNotFoundError / ValueError naming the problem."""
    path = Path(root) / MANIFEST_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{root}: no {MANIFEST_FILE} (not a shard directory)")
    raw = json.loads(path.read_text())
    for key in ("format", "shards"):
        if key not in raw:
            raise ValueError(f"{path}: missing field {key!r}")
    if not raw["shards"]:
        raise ValueError(f"{path}: lists no shards")
    return raw


def union_manifest(sources: list[Path], out: Path) -> dict:
    """The manifest of `out` listing every shard of `sources` (relative to `out`); ValueError when
    the sources differ in format, in a shared header field or in a render field."""
    if not sources:
        raise ValueError("a union needs at least one source directory")
    if len({Path(s).resolve() for s in sources}) != len(sources):
        raise ValueError(f"a source is listed twice: {[str(s) for s in sources]}")
    raws = [read_source(s) for s in sources]
    first = raws[0]
    shared = {k: v for k, v in first.items() if k not in PER_SOURCE}
    for source, raw in zip(sources[1:], raws[1:]):
        other = {k: v for k, v in raw.items() if k not in PER_SOURCE}
        if other != shared:
            keys = sorted(k for k in set(other) | set(shared) if other.get(k) != shared.get(k))
            raise ValueError(f"{source}: differs from {sources[0]} in {keys}; only sources of one format and "
                             "storage can be joined")
    generators = [raw.get("generator", {}) for raw in raws]
    for key in RENDER_FIELDS:
        values = {json.dumps(g.get(key)) for g in generators if key in g}
        if len(values) > 1:
            raise ValueError(f"the sources were rendered with different {key!r} ({sorted(values)}); a network "
                             "trained on their union would see two kinds of views")
    generator = {k: v for k, v in generators[0].items() if all(g.get(k) == v for g in generators)}
    categories = list(dict.fromkeys(c for raw in raws for c in raw.get("categories", [])))
    shards, records = [], []
    for i, (source, raw) in enumerate(zip(sources, raws)):
        for entry in raw["shards"]:
            file = os.path.relpath(Path(source).resolve() / entry["file"], Path(out).resolve())
            shards.append({**entry, "file": file, "source": i})
        records.append({**{k: v for k, v in raw.items() if k != "shards"}, "path": str(source),
                        "n_shards": len(raw["shards"]), "samples": sum(int(e["samples"]) for e in raw["shards"])})
    return {**shared, "categories": categories, "seed": int(first.get("seed", 0)), "generator": generator,
            "scenes": sum(int(raw.get("scenes", 0)) for raw in raws), "sources": records, "shards": shards}


def write_union(sources: list[Path], out: Path) -> dict:
    """Write `out`/manifest.json (see `union_manifest`); refuses an `out` that holds shards of its own."""
    out = Path(out)
    if out.exists() and any(p.suffix == ".npz" for p in out.iterdir()):
        raise ValueError(f"{out}: holds shard files of its own; a union directory holds only its manifest")
    manifest = union_manifest(sources, out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / MANIFEST_FILE, json.dumps(manifest, indent=1))
    return manifest


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m perception.training.shard_union",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("sources", nargs="+", type=Path, help="shard directories (each with a manifest.json)")
    parser.add_argument("--out", required=True, type=Path, help="the union directory to write")
    args = parser.parse_args(argv)
    try:
        manifest = write_union(args.sources, args.out)
    except (OSError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    samples = sum(int(e["samples"]) for e in manifest["shards"])
    print(f"{args.out}: {samples} samples in {len(manifest['shards'])} shards from {len(args.sources)} sources")
    return 0


if __name__ == "__main__":
    sys.exit(main())
