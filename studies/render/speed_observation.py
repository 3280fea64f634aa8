"""Seconds per stage of a full default observation (`env.reset`), arms interleaved seed by seed.

    python -m studies.render.speed_observation [--seeds 6] [--arm before=CHECKOUT] [--arm fast=@ir_scale=2] \
        [--out results/speed_observation.json]

Each arm is a worker process holding one default `TransparentGraspEnv` (640x480, active-stereo
sensor): "after" is this tree; `--arm LABEL=DIR` runs the env of another checkout (say the
revision before a speed-up, `git worktree add DIR REV`); `--arm LABEL=[DIR]@key=value,...`
also re-builds the env's renderer with those RenderConfig fields (this tree's fields when DIR
is empty). Every worker first resets once with the warm-up seed (kernel compilation, OIDN's
network, hull caches), then the seeds follow, each one through every arm in turn, the order
alternating from seed to seed so that the machine's load falls on the arms alike. Printed and
written: the median per stage of each arm (the env's own `timings`: scene load, RGB left and
right, OIDN, ground-truth maps, IR render and matching, physics reset; `total` is the wall time
of `reset`, `other` what the stages leave of it, `total_cpu` the CPU seconds of the worker's
threads during it, which a loaded machine inflates less than the wall time), the per-reset rows
with the 1-minute load average after each, the load before and after, and the CPU and cores.
Every other arm's observations are also compared with "after"'s of the same seed
(`compare_observations`: RGB values and depth pixels that differ, the largest RGB difference,
and the PSNR between the two over the glass pixels), so a speed-up shows whether it kept the
networks' inputs as they were.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from eval.bench.environment import cpu_model

STAGES = ("load", "rgb_left", "rgb_right", "denoise", "gt_maps", "ir_render", "ir_matching", "physics_reset")

_WORKER = r"""
import json, os, sys, time
root, overrides, out_dir = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3]
if root:
    sys.path.insert(0, root)
    os.chdir(root)
from dataclasses import replace
from envs.transparent_grasp_env import TransparentGraspEnv
env = TransparentGraspEnv()
if overrides:
    from envs.renderer import StereoRenderer
    old = env.renderer
    env.renderer = StereoRenderer(replace(old.config, **overrides), sensor=old.sensor, backend=old.backend)
print(json.dumps({"ready": True, "config": repr(env.renderer.config)}), flush=True)
for line in sys.stdin:
    start, cpu = time.perf_counter(), time.process_time()
    obs, _ = env.reset(seed=int(line))
    total, cpu = time.perf_counter() - start, time.process_time() - cpu
    import numpy
    path = os.path.join(out_dir, f"{int(line)}.npz")
    numpy.savez(path, **{k: obs[k] for k in ("left_rgb", "right_rgb", "depth", "instance_mask")})
    print(json.dumps({**env.timings, "total": total, "total_cpu": cpu, "load_1min": os.getloadavg()[0],
                      "observation": path}), flush=True)
"""


def parse_arm(text: str) -> tuple[str, str, dict]:
    """"LABEL=[DIR][@key=value,...]" -> (label, checkout dir or "", RenderConfig overrides)."""
    label, sep, rest = text.partition("=")
    if not sep or not label:
        raise ValueError(f"arm {text!r} is not LABEL=[DIR][@key=value,...]")
    root, _, fields = rest.partition("@")
    overrides = {}
    for item in filter(None, fields.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"arm {label}: {item!r} is not key=value")
        try:
            overrides[key] = json.loads(value)  # numbers, true/false, lists
        except json.JSONDecodeError:
            overrides[key] = value              # a bare word: a string
    if root and not (Path(root) / "envs" / "transparent_grasp_env.py").is_file():
        raise ValueError(f"arm {label}: {root} is not a checkout of this project")
    return label, str(Path(root).resolve()) if root else "", overrides


class Worker:
    """One arm's env in its own process; `reset(seed)` returns that reset's timings."""

    def __init__(self, root: str, overrides: dict, out_dir: str):
        self.process = subprocess.Popen([sys.executable, "-c", _WORKER, root, json.dumps(overrides), out_dir],
                                        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                        cwd=root or None)
        self.config = self._answer()["config"]

    def _answer(self) -> dict:
        for line in self.process.stdout:
            if line.startswith("{"):
                return json.loads(line)
        raise RuntimeError(f"the worker stopped (exit code {self.process.wait()})")

    def reset(self, seed: int) -> dict:
        self.process.stdin.write(f"{seed}\n")
        self.process.stdin.flush()
        return self._answer()

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def with_other(row: dict) -> dict:
    """`row` plus `other`: the reset's wall time the named stages do not account for."""
    return {**row, "other": row["total"] - sum(row.get(k, 0.0) for k in STAGES)}


def compare_observations(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> dict:
    """How observation `b` differs from `a` (same seed): RGB values (both views, uint8) and depth
    pixels that differ, the largest RGB difference in levels, and the PSNR (dB) of `b` against `a`
    over `a`'s glass pixels (`instance_mask` > 0) of both views, None where they are equal."""
    rgb_a = np.stack([a["left_rgb"], a["right_rgb"]]).astype(np.int16)
    rgb_b = np.stack([b["left_rgb"], b["right_rgb"]]).astype(np.int16)
    if rgb_a.shape != rgb_b.shape or a["depth"].shape != b["depth"].shape:
        raise ValueError(f"observations of different sizes: {rgb_a.shape} and {rgb_b.shape}")
    difference = np.abs(rgb_a - rgb_b)
    depth_a, depth_b = a["depth"], b["depth"]
    depth_differs = ~((depth_a == depth_b) | (np.isnan(depth_a) & np.isnan(depth_b)))
    glass = a["instance_mask"] > 0
    glass_difference = difference[:, glass].astype(float)  # (2, glass pixels, 3)
    mse = float((glass_difference ** 2).mean()) if glass_difference.size else 0.0
    return {"rgb_values_differing": int((difference > 0).sum()), "rgb_values": int(difference.size),
            "rgb_max_difference": int(difference.max()), "depth_pixels_differing": int(depth_differs.sum()),
            "glass_psnr_db": None if mse == 0 else float(10 * np.log10(255.0 ** 2 / mse))}


def _load(path: str) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def medians(rows: list[dict]) -> dict:
    keys = [k for k in (*STAGES, "total", "other", "total_cpu", "load_1min") if all(k in r for r in rows)]
    return {k: float(np.median([r[k] for r in rows])) for k in keys}


def run(arms: list[tuple[str, str, dict]], seeds: list[int], warmup_seed: int) -> dict:
    """Interleaved resets of every arm; the result dict that `main` writes."""
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as scratch:
        dirs = {label: Path(scratch) / label for label, _, _ in arms}
        for d in dirs.values():
            d.mkdir()
        workers = {label: Worker(root, overrides, str(dirs[label])) for label, root, overrides in arms}
        try:
            for worker in workers.values():
                worker.reset(warmup_seed)
            rows: dict[str, list[dict]] = {label: [] for label in workers}
            for n, seed in enumerate(seeds):
                order = list(workers) if n % 2 == 0 else list(workers)[::-1]
                for label in order:
                    rows[label].append({"seed": seed, **with_other(workers[label].reset(seed))})
                reference = _load(rows["after"][-1].pop("observation"))
                for label in list(workers)[1:]:
                    rows[label][-1]["vs_after"] = compare_observations(reference,
                                                                       _load(rows[label][-1].pop("observation")))
                print(f"  seed {seed}: " + ", ".join(f"{label} {rows[label][-1]['total']:.2f} s" for label in workers)
                      + f" (load {os.getloadavg()[0]:.2f})", flush=True)
        finally:
            for worker in workers.values():
                worker.close()
    return {"seeds": seeds, "warmup_seed": warmup_seed, "cpu": cpu_model(), "cores": os.cpu_count(),
            "load_average_1_5_15min": {"before": list(load_before), "after": list(os.getloadavg())},
            "arms": {label: {"checkout": root or "this tree", "render_config_overrides": overrides,
                             "render_config": workers[label].config, "median_seconds": medians(rows[label]),
                             **({"vs_after": differences(rows[label])} if label != "after" else {}),
                             "per_reset": rows[label]} for label, root, overrides in arms}}


def differences(rows: list[dict]) -> dict:
    """An arm's observation differences from "after" summed over its seeds; the lowest glass PSNR
    (None: glass pixels equal in every seed)."""
    keys = ("rgb_values_differing", "rgb_values", "depth_pixels_differing")
    psnrs = [r["vs_after"]["glass_psnr_db"] for r in rows if r["vs_after"]["glass_psnr_db"] is not None]
    return {**{k: sum(r["vs_after"][k] for r in rows) for k in keys},
            "rgb_max_difference": max(r["vs_after"]["rgb_max_difference"] for r in rows),
            "glass_psnr_db_min": min(psnrs) if psnrs else None}


def print_table(result: dict) -> None:
    arms = result["arms"]
    keys = list(next(iter(arms.values()))["median_seconds"])
    print(f"median seconds over seeds {result['seeds']} (after warm-up seed {result['warmup_seed']}), "
          f"{result['cores']} cores, {result['cpu']}, load {result['load_average_1_5_15min']['before'][0]:.2f} "
          f"before / {result['load_average_1_5_15min']['after'][0]:.2f} after:")
    print(f"  {'stage':14}" + "".join(f"{label:>12}" for label in arms))
    for k in keys:
        print(f"  {k:14}" + "".join(f"{a['median_seconds'].get(k, float('nan')):12.3f}" for a in arms.values()))
    for label, arm in arms.items():
        if "vs_after" in arm:
            d = arm["vs_after"]
            psnr = d["glass_psnr_db_min"]
            print(f"  {label} against after: {d['rgb_values_differing']} of {d['rgb_values']} RGB values differ "
                  f"(at most {d['rgb_max_difference']} levels), {d['depth_pixels_differing']} depth pixels; "
                  + (f"glass PSNR at least {psnr:.1f} dB" if psnr is not None else "glass pixels equal"))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="resets per arm after the warm-up")
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--warmup-seed", type=int, default=0)
    parser.add_argument("--arm", action="append", default=[], metavar="LABEL=[DIR][@key=value,...]",
                        help="another arm besides 'after' (this tree, default config); repeatable")
    parser.add_argument("--out", type=Path, default=Path("out/speed_observation.json"))
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error("--seeds must be >= 1")
    try:
        arms = [("after", "", {})] + [parse_arm(a) for a in args.arm]
    except ValueError as err:
        parser.error(str(err))
    if len({label for label, _, _ in arms}) != len(arms):
        parser.error("arm labels must differ (and 'after' is taken)")
    result = run(arms, list(range(args.first_seed, args.first_seed + args.seeds)), args.warmup_seed)
    print_table(result)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
