"""Render one random scene and write every image to a folder, with a contact sheet.

    python -m envs.demo --out out/demo [--seed 0] [--split test] [--width 640 --height 480 --spp 16]

Writes left/right RGB, the IR pair, sensor and ground-truth depth, both views' instance masks,
front/back NOCS maps of both views (PNG, plus the raw arrays in `maps.npz`), and
`contact_sheet.png`; prints the per-stage timings.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from envs.camera import Intrinsics
from envs.mitsuba_scene import RenderConfig
from physics.world import PhysicsWorld
from envs.renderer import StereoRenderer
from envs.scene_sampler import SceneSampling, compose_scene, sample_assets
from envs.visualize import colorize_depth, colorize_mask, contact_sheet, nocs_image


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/demo"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", default="test")
    parser.add_argument("--objects", type=int, nargs=2, default=(3, 5), metavar=("MIN", "MAX"))
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--fx", type=float, default=None, help="focal length in px (default: 600 at 640 px)")
    parser.add_argument("--spp", type=int, default=RenderConfig.spp)
    parser.add_argument("--backend", default=None, help="auto, cuda, llvm or scalar")
    args = parser.parse_args(argv)

    import cv2

    rng = np.random.default_rng(args.seed)
    sampling = SceneSampling(split=args.split, num_objects=tuple(args.objects))
    assets = sample_assets(rng, sampling)
    world = PhysicsWorld()
    report = world.reset(assets, rng)
    poses = [world.object_pose(i) for i in range(len(assets))]
    world.close()
    intrinsics = Intrinsics(args.width, args.height, args.fx or 600.0 * args.width / 640)
    spec = compose_scene(rng, assets, poses, intrinsics, sampling)
    renderer = StereoRenderer(RenderConfig(width=args.width, height=args.height, spp=args.spp), backend=args.backend)
    out = renderer.render(spec)

    args.out.mkdir(parents=True, exist_ok=True)
    images = {
        "left": out.left_rgb, "right": out.right_rgb, "ir_left": out.ir_left, "ir_right": out.ir_right,
        "depth_sensor": colorize_depth(out.depth, *_range(out.left.depth)),
        "depth_gt": colorize_depth(out.left.depth, *_range(out.left.depth)),
        "mask_left": colorize_mask(out.left.instance_mask), "mask_right": colorize_mask(out.right.instance_mask),
        "nocs_front_left": nocs_image(out.left.front_nocs), "nocs_back_left": nocs_image(out.left.back_nocs),
        "nocs_front_right": nocs_image(out.right.front_nocs), "nocs_back_right": nocs_image(out.right.back_nocs),
    }
    for name, img in images.items():
        cv2.imwrite(str(args.out / f"{name}.png"), img[..., ::-1] if img.ndim == 3 else img)
    np.savez_compressed(args.out / "maps.npz", depth_sensor=out.depth, depth_gt=out.left.depth,
                        mask_left=out.left.instance_mask, mask_right=out.right.instance_mask,
                        front_left=out.left.front_nocs, back_left=out.left.back_nocs,
                        front_right=out.right.front_nocs, back_right=out.right.back_nocs)
    names = ", ".join(f"{o.asset.name}" for o in spec.objects)
    contact_sheet(list(images.items()), args.out / "contact_sheet.png",
                  title=f"seed {args.seed}: {names} ({renderer.backend}, {args.spp} spp)")
    summary = {"seed": args.seed, "backend": renderer.backend, "objects": [o.asset.name for o in spec.objects],
               "settle": {"settled": report.settled, "attempts": report.attempts, "problems": report.problems},
               "timings_s": out.timings, "total_s": sum(out.timings.values())}
    (args.out / "demo.json").write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary, indent=1))
    print(f"wrote {len(images)} images and contact_sheet.png to {args.out}")


def _range(depth_gt: np.ndarray) -> tuple[float, float]:
    valid = depth_gt[depth_gt > 0]
    return float(np.percentile(valid, 1)), float(np.percentile(valid, 99))


if __name__ == "__main__":
    main()
