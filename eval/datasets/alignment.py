"""Per-object alignment of TOD's mesh frames to our canonical (NOCS) frame.

    python -m eval.datasets.alignment --objects keypose/objects --out eval/datasets/tod_alignment.json

The rule is the one our procedural assets follow (docs/design.md §Frames): y up along the
object's axis, a mug's handle along +x, origin at the centre of the tight bounding box. From a
KeyPose object file (`eval.datasets.tod_objects`):
- y = keypoint 0 (top centre) minus keypoint 1 (bottom centre), normalised;
- x = for a mug, the handle keypoint's offset from the axis, perpendicular to y; for bottles and
  cups (symmetric about y) the mesh's +y axis made perpendicular to y (TOD's meshes are z up with
  the handle along +y, so this is the direction a handle would take);
- z = x × y; the box is the vertices' tight box in these axes, its centre the origin.

An entry holds `R_mesh_canonical` (3, 3; columns are the canonical axes in mesh coordinates),
`t_mesh_canonical` (3,; the box centre in mesh coordinates), `extents` (3,; metres) and
`keypoints_canonical` (K, 3; the object's keypoints in the canonical frame, what the reader fits
a frame's keypoints to), so a point maps as p_mesh = R @ p_canonical + t.
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from common.atomic import atomic_write_text
from eval.datasets.tod_objects import ObjectFileError, TodObject, read_object

TABLE_PATH = Path(__file__).with_name("tod_alignment.json")
"""The table shipped in the tree (written by this module's command)."""
CATEGORY_PREFIXES = ("bottle", "cup", "mug")


class AlignmentError(ValueError):
    """An object without a usable alignment (no entry, a degenerate mesh); names the object."""


@dataclass(frozen=True)
class Alignment:
    """Mesh frame -> canonical frame of one object: p_mesh = R_mesh_canonical @ p + t_mesh_canonical."""

    R_mesh_canonical: np.ndarray
    t_mesh_canonical: np.ndarray
    extents: np.ndarray
    keypoints: np.ndarray
    """(K, 3) the object's keypoints in the canonical frame."""

    @property
    def T_mesh_canonical(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = self.R_mesh_canonical, self.t_mesh_canonical
        return T

    def to_json(self) -> dict:
        return {"R_mesh_canonical": self.R_mesh_canonical.tolist(), "t_mesh_canonical": self.t_mesh_canonical.tolist(),
                "extents": self.extents.tolist(), "keypoints_canonical": self.keypoints.tolist()}

    @classmethod
    def from_json(cls, raw: dict) -> "Alignment":
        return cls(np.asarray(raw["R_mesh_canonical"], np.float64).reshape(3, 3),
                   np.asarray(raw["t_mesh_canonical"], np.float64).reshape(3),
                   np.asarray(raw["extents"], np.float64).reshape(3),
                   np.asarray(raw["keypoints_canonical"], np.float64).reshape(-1, 3))


def category_of(name: str) -> str | None:
    """bottle / cup / mug from a TOD object name (`mug_3`, `bottle_test_007`), None for others."""
    prefix = name.split("_")[0]
    return prefix if prefix in CATEGORY_PREFIXES else None


def _unit(v: np.ndarray, what: str, name: str) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    if not norm > 1e-9:
        raise AlignmentError(f"object {name}: {what} is degenerate (length {norm:.3g})")
    return v / norm


def derive_alignment(obj: TodObject, category: str) -> Alignment:
    """The canonical frame of `obj` by the rule of this module's docstring."""
    top, bottom = obj.keypoints[0], obj.keypoints[1]
    y = _unit(top - bottom, "the axis from keypoint 1 to keypoint 0", obj.name)
    if category == "mug":
        if len(obj.keypoints) < 3:
            raise AlignmentError(f"object {obj.name}: a mug needs a handle keypoint (kp.002)")
        off = obj.keypoints[2] - bottom
    else:
        off = np.array([0.0, 1.0, 0.0])
    x = _unit(off - (off @ y) * y, "the handle direction" if category == "mug" else "the mesh +y axis", obj.name)
    R = np.stack([x, y, np.cross(x, y)], axis=1)
    local = obj.vertices @ R  # vertex coordinates along the canonical axes
    lo, hi = local.min(0), local.max(0)
    centre = 0.5 * (lo + hi)
    return Alignment(R, R @ centre, hi - lo, obj.keypoints @ R - centre)


def read_table(path: str | Path) -> dict[str, Alignment]:
    """{object name: Alignment} of an alignment table file; ValueError naming the file."""
    path = Path(path)
    try:
        raw = json.loads(path.read_text())
        return {name: Alignment.from_json(entry) for name, entry in raw["objects"].items()}
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise AlignmentError(f"{path}: not an alignment table ({type(err).__name__}: {err})") from None


def table_json(alignments: dict[str, Alignment], source: str) -> str:
    """The table file's text: the rule, where the meshes came from, one entry per object."""
    return json.dumps({"rule": "eval/datasets/alignment.py (canonical frame: y up, mug handle +x, box-centred)",
                       "source": source, "objects": {n: a.to_json() for n, a in sorted(alignments.items())}},
                      indent=1) + "\n"


def derive_table(objects_dir: str | Path) -> dict[str, Alignment]:
    """Alignments of every bottle, cup and mug object file in `objects_dir`."""
    paths = sorted(p for p in Path(objects_dir).glob("*.obj") if category_of(p.stem))
    if not paths:
        raise AlignmentError(f"{objects_dir}: no bottle_*, cup_* or mug_* .obj files")
    return {p.stem: derive_alignment(read_object(p), category_of(p.stem)) for p in paths}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m eval.datasets.alignment", description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", type=Path, required=True, help="folder of KeyPose object files (<name>.obj)")
    parser.add_argument("--out", type=Path, default=TABLE_PATH)
    args = parser.parse_args(argv)
    try:
        table = derive_table(args.objects)
        atomic_write_text(args.out, table_json(table, str(args.objects)))
    except (AlignmentError, ObjectFileError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for name, a in sorted(table.items()):
        print(f"{name:16} extents {np.round(a.extents * 100, 2).tolist()} cm")
    print(f"{len(table)} objects -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
