"""A checkpoint as it was committed at an earlier commit, unpacked for the learning curve.

    python -m studies.checkpoints.earlier --commit 42a165b --path assets/checkpoints/stereopose_cpu \
        --out ~/.cache/transparent-grasp/lineage/stereopose_42a165b

Earlier stages of a shipped network are in git's history: this writes the files of `--path` at
`--commit` into `--out` (the weights, config.json, train.json, ...). A checkpoint committed without
a render_settings.json gets one from its training data's generator, so that validation renders its
scenes as the checkpoint was trained: a generator that does not name "denoise" predates denoised
training data and rendered raw views with the earlier renderer (`envs.render_settings.RAW_16SPP_RENDER`
at the generator's spp and image size).
"""
from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import tarfile
from pathlib import Path, PurePosixPath

from envs.render_settings import RAW_16SPP_RENDER, generator_render_settings, read_render_settings, write_render_settings


def unpack(commit: str, path: str, out: Path, repo: Path = Path(".")) -> list[str]:
    """The files directly under `path` at `commit`, written into `out`; returns their names."""
    archive = subprocess.run(["git", "-C", str(repo), "archive", commit, path], capture_output=True)
    if archive.returncode != 0:
        raise ValueError(f"git archive {commit} {path}: {archive.stderr.decode().strip()}")
    out.mkdir(parents=True, exist_ok=True)
    names = []
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as tar:
        for member in tar.getmembers():
            if not member.isfile() or not PurePosixPath(member.name).is_relative_to(path):
                continue
            relative = PurePosixPath(member.name).relative_to(path)
            if len(relative.parts) == 1:
                (out / relative.name).write_bytes(tar.extractfile(member).read())
                names.append(relative.name)
    if "model.pt" not in names:
        raise ValueError(f"{path} at {commit} holds no model.pt")
    return sorted(names)


def trained_render_settings(train_record: dict) -> dict:
    """The render settings of a checkpoint's training data, from its train.json record."""
    generator = (train_record.get("data") or {}).get("generator")
    if not generator:
        raise ValueError("train.json names no data generator: the rendering it was trained on is unknown")
    if "denoise" in generator:
        return generator_render_settings(generator)
    return {**RAW_16SPP_RENDER, "spp": int(generator["spp"]), "image_size": [int(generator["width"]),
                                                                             int(generator["height"])]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m studies.checkpoints.earlier", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--commit", required=True)
    parser.add_argument("--path", required=True, help="the checkpoint directory inside the repository")
    parser.add_argument("--out", required=True, type=Path)
    args = parser.parse_args(argv)
    try:
        names = unpack(args.commit, args.path.rstrip("/"), args.out)
        if read_render_settings(args.out) is None:
            record = json.loads((args.out / "train.json").read_text()) if "train.json" in names else {}
            write_render_settings(args.out, trained_render_settings(record),
                                  f"from the training data's generator (checkpoint of commit {args.commit})")
    except (ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(f"{args.path} at {args.commit} -> {args.out}: {', '.join(names)}; render settings "
          f"{json.dumps(read_render_settings(args.out))}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
