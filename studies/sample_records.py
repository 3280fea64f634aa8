"""SYNTHETIC records for trying the scorer: `python -m studies.sample_records OUT.jsonl`.

Nothing here comes from a simulator or an estimator. Ground truths are drawn like tabletop
scenes (upright objects of plausible size, a camera looking down at 0.4–0.9 m); each synthetic
estimator perturbs them with its own noise level, misses some objects, adds spurious
predictions, ranks by a score that falls with its error, and "grasps" with a success
probability that falls with the pose error. Estimator names start with `synthetic-`; every
record carries `"extras": {"synthetic": true}`.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

from assets.categories import CATEGORIES
from eval.records import RecordWriter
from physics.transforms import rot_y

SIZES = {"bottle": ((0.06, 0.09), (0.18, 0.30)), "cup": ((0.07, 0.10), (0.08, 0.12)),
         "mug": ((0.08, 0.11), (0.08, 0.11))}
"""(width range, height range) in metres; a mug's box is 1.35 × its body width along x (handle)."""


@dataclass(frozen=True)
class SyntheticEstimator:
    name: str
    rot_deg: float
    """standard deviation of the rotation noise (degrees, about a random axis)"""
    trans_cm: float
    """standard deviation of the translation noise per axis (cm)"""
    size: float
    """standard deviation of the relative extents error"""
    miss: float
    """probability of no prediction for an object"""
    spurious: float
    """expected spurious predictions per scene"""
    latency_s: float
    """median latency per record"""


ESTIMATORS = (
    SyntheticEstimator("synthetic-precise", 2.0, 0.4, 0.03, 0.01, 0.02, 0.30),
    SyntheticEstimator("synthetic-medium", 6.0, 1.5, 0.08, 0.05, 0.10, 0.12),
    SyntheticEstimator("synthetic-coarse", 15.0, 4.0, 0.15, 0.12, 0.30, 0.05),
)


def _random_rotation(rng, n, sigma_deg):
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = np.radians(np.abs(rng.normal(0, sigma_deg, n)))
    K = np.zeros((n, 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K -= np.swapaxes(K, 1, 2)
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * K + (1 - c) * K @ K


def _ground_truth(rng, n):
    """n objects: (category, R, t, extents, handle_visible) arrays."""
    cat = rng.choice(CATEGORIES, n)
    width = np.array([rng.uniform(*SIZES[c][0]) for c in cat])
    height = np.array([rng.uniform(*SIZES[c][1]) for c in cat])
    ext = np.stack([width * np.where(cat == "mug", 1.35, 1.0), height, width], 1)
    # camera pitched down by `tilt`: world up is (0, −cos, −sin) in camera axes (x right, y down)
    tilt = np.radians(rng.uniform(30, 60, n))
    c, s = np.cos(tilt), np.sin(tilt)
    Rc = np.zeros((n, 3, 3))
    Rc[:, 0, 0], Rc[:, 1, 1], Rc[:, 2, 1], Rc[:, 1, 2], Rc[:, 2, 2] = 1, -c, -s, s, -c
    R = Rc @ rot_y(rng.uniform(0, 2 * np.pi, n))
    t = np.stack([rng.uniform(-0.15, 0.15, n), rng.uniform(-0.1, 0.1, n), rng.uniform(0.4, 0.9, n)], 1)
    handle = (cat == "mug") & (rng.random(n) < 0.7)
    return cat, R, t, ext, handle


def synthesise(n_scenes: int, seed: int = 0, estimators=ESTIMATORS, objects=(1, 5)):
    """Yield synthetic records (dicts in the eval.records format) for `n_scenes` scenes."""
    rng = np.random.default_rng(seed)
    for s in range(n_scenes):
        n = int(rng.integers(objects[0], objects[1] + 1))
        cat, R, t, ext, handle = _ground_truth(rng, n)
        gts = [{"R": R[i], "t": t[i], "extents": ext[i], "handle_visible": bool(handle[i])} for i in range(n)]
        for est in estimators:
            Rn = R @ _random_rotation(rng, n, est.rot_deg)
            tn = t + rng.normal(0, est.trans_cm / 100, (n, 3))
            en = ext * np.exp(rng.normal(0, est.size, (n, 3)))
            err = np.degrees(np.arccos(np.clip((np.trace(np.swapaxes(R, 1, 2) @ Rn, axis1=1, axis2=2) - 1) / 2, -1, 1)))
            dist = 100 * np.linalg.norm(t - tn, axis=1)
            score = 1 / (1 + 0.05 * err + 0.3 * dist) * rng.uniform(0.7, 1.0, n)
            p_grasp = 0.97 * np.exp(-err / 60 - dist / 8)
            miss = rng.random(n) < est.miss
            for i in range(n):
                pred = None if miss[i] else {"R": Rn[i], "t": tn[i], "extents": en[i], "score": float(score[i])}
                grasp = None if miss[i] else {"success": bool(rng.random() < p_grasp[i]), "synthetic": True}
                yield {"scene": f"synthetic-{s:05d}", "estimator": est.name, "category": str(cat[i]),
                       "object": i + 1, "gt": gts[i], "pred": pred, "grasp": grasp,
                       "latency_s": float(est.latency_s * np.exp(rng.normal(0, 0.25))), "extras": {"synthetic": True}}
            for j in range(int(rng.poisson(est.spurious))):
                c, Rf, tf, ef, _ = _ground_truth(rng, 1)
                yield {"scene": f"synthetic-{s:05d}", "estimator": est.name, "category": str(c[0]),
                       "object": f"spurious-{j}", "gt": None,
                       "pred": {"R": Rf[0], "t": tf[0], "extents": ef[0], "score": float(rng.uniform(0.05, 0.5))},
                       "grasp": None, "latency_s": None, "extras": {"synthetic": True}}


def write_sample(path, n_scenes: int = 60, seed: int = 0, estimators=ESTIMATORS) -> int:
    """Write synthetic records to `path` (overwriting it); returns how many."""
    with RecordWriter(path, append=False) as w:
        for rec in synthesise(n_scenes, seed, estimators):
            w.write(rec)
        return w.count


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.sample_records", description=__doc__.split("\n\n")[0])
    p.add_argument("out", help="records file to write (JSON Lines)")
    p.add_argument("--scenes", type=int, default=60)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args(argv)
    n = write_sample(args.out, args.scenes, args.seed)
    print(f"wrote {n} SYNTHETIC records ({args.scenes} scenes, estimators "
          f"{', '.join(e.name for e in ESTIMATORS)}) to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
