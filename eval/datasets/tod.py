"""Reader of the TOD dataset layout (KeyPose's real stereo data) into the env's observations.

Layout (one object per frame; docs/tod.md):

    ROOT/<object>/texture_<i>_pose_<j>/data_params.pbtxt    DataParams: resx, resy, num_kp, camera
    ROOT/<object>/texture_<i>_pose_<j>/NNNNNN_L.png, _R.png  stereo RGB (left = reference)
                                      NNNNNN_L.pbtxt, _R.pbtxt  KeyTargets of each view
                                      NNNNNN_mask.png        the object's mask in the left view
                                      NNNNNN_Dt.exr, _Do.exr depth (channel D, m) of the scene with
                                                             the transparent object / an opaque twin

A KeyTargets' `kp_target` has `transform` (16 floats, row-major cam_T_world: the capture's world
frame to the camera), `camera` (fx, fy, cx, cy, baseline, resx, resy) and `keypoints` (u, v in
pixels, z = depth in m, visible). The object's pose is the least-squares rigid fit of its
keypoints, known in our canonical frame from the alignment table (`eval.datasets.alignment`), to
the frame's keypoints back-projected into the left camera.

`read_frame` gives (observation dict, info dict) as `envs.TransparentGraspEnv` does: stereo RGB,
`_Dt` depth (0 = no reading), the left mask as slot 1, a right mask (`NNNNNN_mask_R.png` when
present, else the left mask moved by the disparity of `_Do` depth), K, baseline, and
T_world_camera (the inverse of `transform`; TOD's world frame, not z-up). `info["objects"]` has
the ground truth in the canonical frame, and `info["maps"]["depth_gt"]` is `_Do` depth.
`NNNNNN_extra.json` (written by `envs.export_tod`, absent from TOD) may give the truth that TOD
does not hold: handle_visible, visible_fraction, pixels, source scene and slot. Without it a
mug's handle counts as visible unless its keypoint lies behind the body (`handle_visible`).

Frames that other loaders skip as damaged are left out of `list_frames`; reading one by name is
a `TodError`, as is every missing or malformed file (the message names the file).
"""
from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from assets.categories import CATEGORIES
from eval.datasets.alignment import TABLE_PATH, Alignment, AlignmentError, category_of, derive_alignment, read_table
from eval.datasets.exr import ExrError, read_depth
from eval.datasets.pbtxt import PbtxtError, parse
from eval.datasets.tod_objects import ObjectFileError, read_object

os.environ.setdefault("OPENCV_IO_ENABLE_OPENEXR", "1")
import cv2  # noqa: E402

DAMAGED_FRAMES = frozenset({"mug_3/texture_8_pose_3/000010", "mug_4/texture_4_pose_1/000013"})
"""Frames of the published dataset that other loaders skip as damaged."""
SEQUENCE = re.compile(r"texture_\d+_pose_\d+")
MASK_THRESHOLD = 127
"""Mask pixels above this grey level are the object."""


class TodError(ValueError):
    """A frame that cannot be read; the message names the file and what is wrong."""


@dataclass(frozen=True)
class TodFrame:
    """One frame: ROOT/object/sequence/frame_* files."""

    root: Path
    object: str
    sequence: str
    frame: str

    @property
    def name(self) -> str:
        """object/sequence/frame, e.g. mug_3/texture_8_pose_3/000010 (the records' scene id)."""
        return f"{self.object}/{self.sequence}/{self.frame}"

    def path(self, suffix: str) -> Path:
        return self.root / self.object / self.sequence / f"{self.frame}{suffix}"

    @property
    def params_path(self) -> Path:
        return self.root / self.object / self.sequence / "data_params.pbtxt"


def list_frames(root: str | Path, categories: tuple[str, ...] = ("bottle", "cup", "mug")) -> list[TodFrame]:
    """Every frame of the objects of `categories` under `root`, sorted by name, damaged ones left out."""
    root = Path(root)
    if not root.is_dir():
        raise TodError(f"{root}: not a directory (expected ROOT/<object>/texture_<i>_pose_<j>/)")
    frames = []
    for obj in sorted(p for p in root.iterdir() if p.is_dir() and category_of(p.name) in categories):
        for seq in sorted(p for p in obj.iterdir() if p.is_dir() and SEQUENCE.fullmatch(p.name)):
            for left in sorted(seq.glob("*_L.png")):
                frame = TodFrame(root, obj.name, seq.name, left.name[:-len("_L.png")])
                if frame.name not in DAMAGED_FRAMES:
                    frames.append(frame)
    if not frames:
        raise TodError(f"{root}: no frames of {', '.join(categories)} objects "
                       "(expected ROOT/<object>/texture_<i>_pose_<j>/NNNNNN_L.png)")
    return frames


def _pbtxt(path: Path) -> dict:
    if not path.is_file():
        raise TodError(f"{path}: missing")
    try:
        return parse(path.read_text())
    except (PbtxtError, UnicodeDecodeError) as err:
        raise TodError(f"{path}: not a text protobuf ({err})") from None


def _one(message: dict, field: str, path: Path):
    values = message.get(field)
    if not values:
        raise TodError(f"{path}: no '{field}' field")
    return values[0]


def _number(message: dict, field: str, path: Path) -> float:
    value = _one(message, field, path)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise TodError(f"{path}: '{field}' is {value!r}, not a finite number")
    return float(value)


@dataclass(frozen=True)
class Camera:
    fx: float
    fy: float
    cx: float
    cy: float
    baseline: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


def _camera(message: dict, path: Path) -> Camera:
    cam = _one(message, "camera", path)
    if not isinstance(cam, dict):
        raise TodError(f"{path}: 'camera' is not a message")
    values = [_number(cam, k, path) for k in ("fx", "fy", "cx", "cy", "baseline", "resx", "resy")]
    if min(values[0], values[1], values[4], values[5], values[6]) <= 0:
        raise TodError(f"{path}: camera fx, fy, baseline and resolution must be positive, got {values}")
    return Camera(*values[:5], int(values[5]), int(values[6]))


@dataclass(frozen=True)
class Target:
    """A view's KeyTargets kp_target: cam_T_world (4, 4), camera, keypoints (K, 3) u, v, z."""

    cam_T_world: np.ndarray
    camera: Camera
    keypoints: np.ndarray


def read_target(path: Path) -> Target:
    """The `kp_target` of one frame's .pbtxt."""
    target = _one(_pbtxt(path), "kp_target", path)
    if not isinstance(target, dict):
        raise TodError(f"{path}: 'kp_target' is not a message")
    elements = _one(target, "transform", path).get("element", [])
    if len(elements) != 16 or not all(isinstance(e, (int, float)) and np.isfinite(e) for e in elements):
        raise TodError(f"{path}: kp_target.transform needs 16 finite elements, has {len(elements)}")
    transform = np.asarray(elements, np.float64).reshape(4, 4)
    if abs(np.linalg.det(transform[:3, :3]) - 1) > 1e-3 or np.abs(transform[3] - [0, 0, 0, 1]).max() > 1e-6:
        raise TodError(f"{path}: kp_target.transform is not a rigid transform")
    keypoints = np.array([[_number(k, "u", path), _number(k, "v", path), _number(k, "z", path)]
                          for k in target.get("keypoints", [])]).reshape(-1, 3)
    if len(keypoints) < 2 or np.any(keypoints[:, 2] <= 0):
        raise TodError(f"{path}: kp_target needs 2 or more keypoints with positive z, has {len(keypoints)}")
    return Target(transform, _camera(target, path), keypoints)


def _image(path: Path, flags: int) -> np.ndarray:
    if not path.is_file():
        raise TodError(f"{path}: missing")
    image = cv2.imread(str(path), flags)
    if image is None:
        raise TodError(f"{path}: not a readable image")
    return image


def _rgb(path: Path, camera: Camera) -> np.ndarray:
    image = _image(path, cv2.IMREAD_COLOR)
    if image.shape[:2] != (camera.height, camera.width) or image.dtype != np.uint8:
        raise TodError(f"{path}: {image.shape[1]}x{image.shape[0]} {image.dtype}, expected "
                       f"{camera.width}x{camera.height} uint8 (data_params.pbtxt)")
    return np.ascontiguousarray(image[:, :, ::-1])


def _mask(path: Path, camera: Camera) -> np.ndarray:
    image = _image(path, cv2.IMREAD_UNCHANGED)
    if image.ndim == 3:
        image = image[:, :, 0]
    if image.shape != (camera.height, camera.width):
        raise TodError(f"{path}: mask is {image.shape[::-1]}, expected {camera.width}x{camera.height}")
    return image > MASK_THRESHOLD


def _depth(path: Path, camera: Camera) -> np.ndarray:
    try:
        depth = read_depth(path)
    except ExrError as err:
        raise TodError(str(err)) from None
    if depth.shape != (camera.height, camera.width):
        raise TodError(f"{path}: depth is {depth.shape[::-1]}, expected {camera.width}x{camera.height}")
    return np.where(np.isfinite(depth) & (depth > 0), depth, 0.0).astype(np.float32)


def right_mask_from_depth(mask: np.ndarray, depth: np.ndarray, camera: Camera) -> np.ndarray:
    """The left mask moved into the right view by the disparity fx * baseline / depth of its pixels
    (pixels without depth are dropped), closed with a 3x3 kernel."""
    v, u = np.nonzero(mask & (depth > 0))
    ur = np.rint(u - camera.fx * camera.baseline / depth[v, u]).astype(int)
    keep = (ur >= 0) & (ur < mask.shape[1])
    out = np.zeros(mask.shape, np.uint8)
    out[v[keep], ur[keep]] = 1
    return cv2.morphologyEx(out, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8)).astype(bool)


def fit_pose(model: np.ndarray, observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising sum |R model_i + t - observed_i|^2 (Kabsch; with 2 points the roll about
    their line is the SVD's choice, which symmetric objects do not care about)."""
    cm, co = model.mean(0), observed.mean(0)
    u, _, vt = np.linalg.svd((observed - co).T @ (model - cm))
    d = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt)) or 1.0])
    R = u @ d @ vt
    return R, co - R @ cm


def keypoints_camera(keypoints: np.ndarray, camera: Camera) -> np.ndarray:
    """(K, 3) camera-frame points of (u, v, z) keypoints."""
    u, v, z = keypoints.T
    return np.stack([(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z], axis=1)


def handle_visible(R: np.ndarray, t: np.ndarray, keypoints: np.ndarray, extents: np.ndarray) -> bool:
    """Whether a mug's handle keypoint (canonical keypoints[2]) is in sight: in front of the body's
    axis as seen from the camera, or beside the body (farther from the axis, across the line of
    sight, than the body's radius extents[2] / 2)."""
    top, bottom, handle = keypoints[0], keypoints[1], keypoints[2]
    axis = (top - bottom) / np.linalg.norm(top - bottom)
    foot = bottom + ((handle - bottom) @ axis) * axis
    d, centre = R @ (handle - foot), R @ foot + t
    sight = centre / np.linalg.norm(centre)
    across = np.linalg.norm(d - (d @ sight) * sight)
    return bool(d @ sight < 0 or across > 0.5 * extents[2])


class AlignmentSource:
    """The alignment of each object: from `ROOT/tod_alignment.json`, else the shipped table, else
    derived from its object file in `ROOT/objects/` or `ROOT/../objects/` (KeyPose's layout)."""

    def __init__(self, root: Path):
        self.root = root
        try:
            self.tables = [read_table(p) for p in (root / "tod_alignment.json", TABLE_PATH) if p.is_file()]
        except AlignmentError as err:
            raise TodError(str(err)) from None
        self._derived: dict[str, Alignment] = {}

    def get(self, name: str) -> Alignment:
        for table in self.tables:
            if name in table:
                return table[name]
        if name not in self._derived:
            self._derived[name] = self._derive(name)
        return self._derived[name]

    def _derive(self, name: str) -> Alignment:
        for folder in (self.root / "objects", self.root.parent / "objects"):
            path = folder / f"{name}.obj"
            if path.is_file():
                try:
                    return derive_alignment(read_object(path), category_of(name))
                except (ObjectFileError, AlignmentError) as err:
                    raise TodError(str(err)) from None
        raise TodError(f"object {name}: no alignment (not in {self.root / 'tod_alignment.json'} or {TABLE_PATH}, "
                       f"and no {name}.obj in {self.root / 'objects'} or {self.root.parent / 'objects'}); "
                       "write one with: python -m eval.datasets.alignment --objects KEYPOSE/objects")


def read_frame(frame: TodFrame, alignments: AlignmentSource, max_objects: int = 6) -> tuple[dict, dict]:
    """(observation, info) of one frame in the env's format (see the module docstring)."""
    if frame.name in DAMAGED_FRAMES:
        raise TodError(f"{frame.path('_L.png')}: a known damaged frame of the published dataset (left out by "
                       "list_frames, as other loaders do)")
    category = category_of(frame.object)
    if category is None:
        raise TodError(f"{frame.root / frame.object}: object {frame.object!r} is not a bottle, cup or mug")
    params = _pbtxt(frame.params_path)
    camera = _camera(params, frame.params_path)
    target = read_target(frame.path("_L.pbtxt"))
    left, right = _rgb(frame.path("_L.png"), camera), _rgb(frame.path("_R.png"), camera)
    mask = _mask(frame.path("_mask.png"), camera)
    depth = _depth(frame.path("_Dt.exr"), camera)
    opaque = _depth(frame.path("_Do.exr"), camera)
    right_path = frame.path("_mask_R.png")
    mask_right = _mask(right_path, camera) if right_path.is_file() else right_mask_from_depth(mask, opaque, camera)
    alignment = alignments.get(frame.object)
    model = alignment.keypoints
    if len(model) != len(target.keypoints):
        raise TodError(f"{frame.path('_L.pbtxt')}: {len(target.keypoints)} keypoints, object {frame.object} has "
                       f"{len(model)}")
    R, t = fit_pose(model, keypoints_camera(target.keypoints, camera))
    truth = {"slot": 1, "category": category, "instance": frame.object, "R": R, "t": t,
             "extents": alignment.extents.copy(),
             "handle_visible": category == "mug" and handle_visible(R, t, model, alignment.extents),
             "visible_fraction": 1.0, "pixels": int(mask.sum())}
    extra_path = frame.path("_extra.json")
    if extra_path.is_file():
        try:
            extra = json.loads(extra_path.read_text())
            truth.update({k: type(truth[k])(extra[k]) for k in ("handle_visible", "visible_fraction", "pixels")})
            truth["source"] = {"scene": str(extra["scene"]), "slot": int(extra["slot"])}
        except (ValueError, KeyError, TypeError) as err:
            raise TodError(f"{extra_path}: not an export record ({type(err).__name__}: {err})") from None
    categories = np.full(max_objects, -1, np.int64)
    categories[0] = CATEGORIES.index(category)
    obs = {"left_rgb": left, "right_rgb": right, "depth": depth, "instance_mask": mask.astype(np.uint8),
           "instance_mask_right": mask_right.astype(np.uint8), "category": categories, "K": camera.K,
           "baseline": np.array([camera.baseline], np.float64), "T_world_camera": np.linalg.inv(target.cam_T_world)}
    return obs, {"objects": [truth], "maps": {"depth_gt": opaque}, "frame": frame.name}


class TodDataset:
    """The frames of a TOD root for `categories`, read as (observation, info) by index."""

    def __init__(self, root: str | Path, categories: tuple[str, ...] = ("bottle", "cup", "mug"),
                 max_objects: int = 6):
        self.root = Path(root)
        self.frames = list_frames(self.root, tuple(categories))
        self.alignments = AlignmentSource(self.root)
        self.max_objects = max_objects

    def __len__(self) -> int:
        return len(self.frames)

    def name(self, index: int) -> str:
        return self.frames[index].name

    def read(self, index: int) -> tuple[dict, dict]:
        return read_frame(self.frames[index], self.alignments, self.max_objects)
