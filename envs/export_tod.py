"""Export simulated scenes in the TOD dataset layout (KeyPose's real stereo data).

    python -m envs.export_tod --scenes 20 --out out/tod_sim [--split test] [--categories mug]
        [--num-objects 1 1] [--image-size 640 480] [--spp 4] [--no-denoise] [--sensor active_stereo] [--seed 0]

Scene i is the env's reset with the benchmark's seed of scene i (`scene_seed`), so
`eval.benchmark --seed S` runs the very scenes `--seed S` exports. Each object of a scene becomes
one frame, as TOD has one object per frame:

    OUT/<object>/texture_<scene>_pose_<slot>/data_params.pbtxt   resx, resy, num_kp, camera
        000000_L.png, 000000_R.png      the env's stereo RGB
        000000_L.pbtxt, 000000_R.pbtxt  KeyTargets: cam_T_world of the view, camera, keypoints
        000000_mask.png, _border.png    the object's left mask (0/255) and its 1-pixel border
        000000_Dt.exr, 000000_Do.exr    sensor depth (channel D, m) of the glass scene / its opaque twin
        000000_mask_R.png               the right view's mask (not in TOD)
        000000_extra.json               truth TOD does not hold: scene, slot, handle_visible, ... (not in TOD)
    OUT/objects/<object>.obj            the mesh, z up and handle +y as TOD's, with keypoint parts kp.NNN

`<object>` is the asset's name (`mug_test_003`). Keypoints, as KeyPose's: 0 the top centre of the
axis, 1 the bottom centre, and a mug's 2 its handle's outermost point. Numbers are written at full
precision, so `eval.datasets.tod` reads back the env's observation exactly and its ground truth
to rounding (a bottle's or cup's roll about its axis, which two keypoints do not fix, aside).
"""
from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

from assets import CATEGORIES, GlassAsset
from common.atomic import atomic_write_text
from envs.renderer import StereoRenderer
from envs.transparent_grasp_env import TransparentGraspEnv

MESH_FROM_CANONICAL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Rotation canonical -> exported mesh frame: canonical y (up) becomes z, the handle's +x becomes +y."""
KEYPOINT_HALF_SIDE = 0.0005
"""Half side (m) of the small cube of vertices that marks a keypoint in an object file."""


def scene_seed(seed: int, index: int) -> int:
    """The env seed of scene `index`, the benchmark's rule (`eval.bench.config.scene_seed`)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def axis_centre(asset: GlassAsset) -> np.ndarray:
    """(3,) the body's axis at mid-height in the canonical frame: the centre of the non-handle
    faces' x and z ranges, y = 0."""
    body = asset.vertices[np.unique(asset.faces[asset.part_labels == 0])]
    lo, hi = body.min(0), body.max(0)
    return np.array([0.5 * (lo[0] + hi[0]), 0.0, 0.5 * (lo[2] + hi[2])])


def canonical_keypoints(asset: GlassAsset) -> np.ndarray:
    """(K, 3) KeyPose's keypoints in the canonical frame: top and bottom of the axis, and for a
    mug its handle's vertex of largest x, moved onto the plane through the axis (z = axis z)."""
    c = axis_centre(asset)
    lo, hi = asset.vertices.min(0), asset.vertices.max(0)
    points = [np.array([c[0], hi[1], c[2]]), np.array([c[0], lo[1], c[2]])]
    if asset.category == "mug":
        handle = asset.vertices[np.unique(asset.faces[asset.part_labels == 1])]
        tip = handle[np.argmax(handle[:, 0])]
        points.append(np.array([tip[0], tip[1], c[2]]))
    return np.stack(points)


def _f(x: float) -> str:
    return repr(float(x))


def camera_text(K: np.ndarray, baseline: float, width: int, height: int, indent: str) -> str:
    fields = (("fx", K[0, 0]), ("fy", K[1, 1]), ("cx", K[0, 2]), ("cy", K[1, 2]), ("baseline", baseline),
              ("resx", float(width)), ("resy", float(height)))
    return f"{indent}camera {{\n" + "".join(f"{indent}  {k}: {_f(v)}\n" for k, v in fields) + f"{indent}}}\n"


def target_text(name: str, cam_T_world: np.ndarray, K: np.ndarray, baseline: float, points_cam: np.ndarray,
                width: int, height: int) -> str:
    """One KeyTargets `Target` message (`name { ... }`) for camera-frame keypoints (K, 3)."""
    lines = [f"{name} {{\n  transform {{\n"] + [f"    element: {_f(e)}\n" for e in cam_T_world.reshape(-1)] + ["  }\n"]
    lines.append(camera_text(K, baseline, width, height, "  "))
    for x, y, z in points_cam:
        u, v = K[0, 0] * x / z + K[0, 2], K[1, 1] * y / z + K[1, 2]
        visible = 1.0 if 0 <= u < width and 0 <= v < height else 0.0
        lines.append(f"  keypoints {{\n    u: {_f(u)}\n    v: {_f(v)}\n    x: {_f(u / width)}\n    y: {_f(v / height)}\n"
                     f"    z: {_f(z)}\n    visible: {_f(visible)}\n  }}\n")
    lines.append("}\n")
    return "".join(lines)


def object_text(asset: GlassAsset) -> str:
    """The asset as a KeyPose object file: keypoint cubes `kp.NNN`, then `mesh` (vertices, faces)."""
    c = axis_centre(asset)
    to_mesh = lambda p: (np.asarray(p) - c) @ MESH_FROM_CANONICAL.T
    cube = KEYPOINT_HALF_SIDE * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    lines, offset = [], 0
    for i, kp in enumerate(to_mesh(canonical_keypoints(asset))):
        lines.append(f"o kp.{i:03d}\n")
        lines += [f"v {_f(x)} {_f(y)} {_f(z)}\n" for x, y, z in kp + cube]
        offset += len(cube)
    lines.append("o mesh\n")
    lines += [f"v {_f(x)} {_f(y)} {_f(z)}\n" for x, y, z in to_mesh(asset.vertices)]
    lines += [f"f {a + offset + 1} {b + offset + 1} {c_ + offset + 1}\n" for a, b, c_ in asset.faces]
    return "".join(lines)


def write_depth(path: Path, depth: np.ndarray) -> None:
    """(H, W) metres as a float32 OpenEXR file with one channel `D` (ZIP compression, lossless)."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"D": np.ascontiguousarray(depth, np.float32)}) as exr:
        exr.write(str(path))


def _png(path: Path, image: np.ndarray) -> None:
    import cv2

    if not cv2.imwrite(str(path), image[:, :, ::-1] if image.ndim == 3 else image):
        raise OSError(f"{path}: could not be written")


def write_frame(folder: Path, obs: dict, truth: dict, asset: GlassAsset, opaque_depth: np.ndarray,
                scene: str) -> None:
    """One object's frame (000000_*) and data_params.pbtxt into `folder`."""
    import cv2

    folder.mkdir(parents=True, exist_ok=True)
    h, w = obs["depth"].shape
    K, baseline = obs["K"], float(obs["baseline"][0])
    keypoints = canonical_keypoints(asset)
    points = keypoints @ np.asarray(truth["R"]).T + np.asarray(truth["t"])
    cam_T_world = np.linalg.inv(obs["T_world_camera"])
    right_T_left = np.eye(4)
    right_T_left[0, 3] = -baseline
    views = {"L": (cam_T_world, points), "R": (right_T_left @ cam_T_world, points - [baseline, 0.0, 0.0])}
    for view, (T, p) in views.items():
        target = target_text("kp_target", T, K, baseline, p, w, h)
        atomic_write_text(folder / f"000000_{view}.pbtxt", target + target.replace("kp_target", "proj_targets", 1))
    atomic_write_text(folder / "data_params.pbtxt",
                      f"resx: {w}\nresy: {h}\nnum_kp: {len(keypoints)}\n" + camera_text(K, baseline, w, h, ""))
    slot = truth["slot"]
    mask = np.where(obs["instance_mask"] == slot, 255, 0).astype(np.uint8)
    _png(folder / "000000_L.png", obs["left_rgb"])
    _png(folder / "000000_R.png", obs["right_rgb"])
    _png(folder / "000000_mask.png", mask)
    _png(folder / "000000_mask_R.png", np.where(obs["instance_mask_right"] == slot, 255, 0).astype(np.uint8))
    _png(folder / "000000_border.png", cv2.dilate(mask, np.ones((3, 3), np.uint8)) - mask)
    write_depth(folder / "000000_Dt.exr", obs["depth"])
    write_depth(folder / "000000_Do.exr", opaque_depth)
    extra = {"scene": scene, "slot": slot, "instance": truth["instance"], "handle_visible": bool(truth["handle_visible"]),
             "visible_fraction": float(truth["visible_fraction"]), "pixels": int(truth["pixels"])}
    atomic_write_text(folder / "000000_extra.json", json.dumps(extra, indent=1) + "\n")


def object_name(asset: GlassAsset) -> str:
    """The TOD-style object folder name of an asset: mug-test-003 -> mug_test_003."""
    return asset.name.replace("-", "_")


def export(env: TransparentGraspEnv, scenes: int, out: Path, seed: int = 0, split: str = "test") -> list[Path]:
    """Export scenes 0..scenes-1 of `env` into `out`; returns the frame folders written."""
    opaque = StereoRenderer(replace(env.renderer.config, opaque=True), sensor=env.renderer.sensor,
                            backend=env.renderer.backend)
    folders, objects = [], {}
    for index in range(scenes):
        obs, info = env.reset(seed=scene_seed(seed, index))
        spec = env._spec  # the scene the reset rendered: objects, rig, environment, sampler seed
        opaque_depth, _ = opaque.render_sensor_only(spec)
        assets = {i + 1: env.world.asset(i) for i in env.world.active_indices()}
        for truth in info["objects"]:
            asset = assets[truth["slot"]]
            name = object_name(asset)
            objects[name] = asset
            folder = out / name / f"texture_{index}_pose_{truth['slot']}"
            write_frame(folder, obs, truth, asset, opaque_depth, f"{split}-{index:05d}")
            folders.append(folder)
    for name, asset in objects.items():
        (out / "objects").mkdir(parents=True, exist_ok=True)
        atomic_write_text(out / "objects" / f"{name}.obj", object_text(asset))
    return folders


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m envs.export_tod", description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", type=int, required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--split", default="test", choices=("train", "test"))
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES))
    parser.add_argument("--num-objects", type=int, nargs=2, default=(1, 1), metavar=("MIN", "MAX"))
    parser.add_argument("--image-size", type=int, nargs=2, default=(640, 480), metavar=("W", "H"))
    parser.add_argument("--spp", type=int, default=None)
    parser.add_argument("--denoise", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--sensor", default="active_stereo", choices=("active_stereo", "heuristic", "none"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        if args.scenes < 1:
            raise ValueError(f"--scenes must be >= 1, got {args.scenes}")
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0, got {args.seed}")
        kwargs = {} if args.spp is None else {"spp": args.spp}
        env = TransparentGraspEnv(categories=args.categories, split=args.split, num_objects=list(args.num_objects),
                                  image_size=list(args.image_size), depth_sensor=args.sensor, denoise=args.denoise,
                                  **kwargs)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        folders = export(env, args.scenes, args.out, args.seed, args.split)
    except OSError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    finally:
        env.close()
    print(f"{len(folders)} frames of {args.scenes} scenes -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
