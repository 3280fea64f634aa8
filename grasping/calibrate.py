"""Grasp calibration: success of grasps planned from oracle poses, with and without pose noise.

    python -m grasping.calibrate --trials 100 --categories bottle cup mug \
        --noise 0 5mm/5deg 1cm/10deg 2cm/20deg --out out/calibration

For each category, `--trials` random scenes (3-5 objects of the split, the first of that category)
are dropped and settled; every noise level then plans from the oracle pose of that object (noise of
exactly that size, through a random camera frame) and executes the best grasp from the same saved
state, which is restored afterwards: the noise levels are paired on identical scenes. Prints
success rates with Wilson 95 % intervals and writes `calibration.json` (summary), `trials.jsonl`
(one record per grasp) and `success_vs_noise.png`.
"""
from __future__ import annotations

import argparse
import json
import time
import zlib
from collections import Counter
from pathlib import Path

import numpy as np
from scipy.stats import binomtest
from tqdm import tqdm

from assets import CATEGORIES
from envs.physics import PhysicsWorld
from grasping.execution import GraspExecutor
from grasping.trials import NoiseLevel, TrialSceneConfig, ground_truth, parse_noise, run_trial, sample_assets, sample_camera

MAX_SCENE_DRAWS = 5


def success_interval(successes: int, trials: int) -> tuple[float, float]:
    """Wilson 95 % interval of a success rate (scipy's `proportion_ci(method="wilson")`, no
    continuity correction); (nan, nan) without trials. grasping stays below eval, so it asks scipy
    directly rather than `eval.stats`."""
    if trials == 0:
        return float("nan"), float("nan")
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def scene_seed(seed: int, category: str, trial: int) -> int:
    """Stable seed of one calibration scene."""
    return zlib.crc32(f"{seed}/{category}/{trial}".encode())


def run(categories: list[str], noises: list[NoiseLevel], trials: int, seed: int,
        scene: TrialSceneConfig, progress: bool = True) -> list[dict]:
    """All trials as records {category, trial, noise, success, reason, kind, candidates, wall_time}."""
    records = []
    world = PhysicsWorld()
    executor = GraspExecutor(world)
    bar = tqdm(total=len(categories) * trials * len(noises), disable=not progress, desc="grasp trials")
    try:
        for category in categories:
            for trial in range(trials):
                rng = np.random.default_rng(scene_seed(seed, category, trial))
                for _ in range(MAX_SCENE_DRAWS):
                    start = time.perf_counter()
                    report = world.reset(sample_assets(category, rng, scene), rng)
                    reset_time = time.perf_counter() - start
                    if report.ok:
                        break
                T_wc = sample_camera(rng, scene)
                truth = ground_truth(world, T_wc)
                state = world.save_state()  # drops live contact history: every trial starts identically
                for k, noise in enumerate(noises):
                    outcome = run_trial(executor, 0, T_wc, truth, noise, seed=int(rng.integers(2**31)))
                    records.append({"category": category, "trial": trial, "noise": noise.label,
                                    "success": outcome.success, "reason": outcome.reason, "kind": outcome.kind,
                                    "candidates": outcome.candidates, "wall_time": outcome.wall_time, "detail": outcome.detail,
                                    "reset_time": reset_time, "scene_ok": report.ok})
                    bar.update()
                world.discard_state(state)
    finally:
        bar.close()
        world.close()
    return records


def summarise(records: list[dict], categories: list[str], noises: list[NoiseLevel]) -> dict:
    """{category: {noise label: {n, successes, rate, ci_low, ci_high, reasons, kinds}}}."""
    table = {}
    for category in categories:
        table[category] = {}
        for noise in noises:
            rows = [r for r in records if r["category"] == category and r["noise"] == noise.label]
            wins = sum(r["success"] for r in rows)
            low, high = success_interval(int(wins), len(rows))
            table[category][noise.label] = {
                "n": len(rows), "successes": wins, "rate": wins / len(rows) if rows else 0.0,
                "ci_low": low, "ci_high": high,
                "reasons": dict(Counter(r["reason"] for r in rows if not r["success"])),
                "kinds": dict(Counter(r["kind"] for r in rows))}
    return table


def print_table(table: dict, noises: list[NoiseLevel]) -> None:
    """Success rate [Wilson 95 % interval] per category and noise level."""
    print(f"{'category':10s}" + "".join(f"{n.label:>24s}" for n in noises))
    for category, row in table.items():
        cells = [f"{100 * c['rate']:5.1f}% [{100 * c['ci_low']:4.1f}, {100 * c['ci_high']:5.1f}]" for c in row.values()]
        print(f"{category:10s}" + "".join(f"{c:>24s}" for c in cells))


def plot(table: dict, noises: list[NoiseLevel], path: Path) -> None:
    """Success rate versus noise level, one line per category, Wilson intervals as error bars."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    x = np.arange(len(noises))
    for category, row in table.items():
        cells = [row[n.label] for n in noises]
        rate = np.array([c["rate"] for c in cells])
        err = np.maximum(0.0, [[c["rate"] - c["ci_low"] for c in cells], [c["ci_high"] - c["rate"] for c in cells]])
        ax.errorbar(x, 100 * rate, yerr=100 * err, marker="o", capsize=3, label=category)
    ax.set_xticks(x, [n.label for n in noises])
    ax.set_xlabel("oracle pose noise (translation / rotation)")
    ax.set_ylabel("grasp success (%)")
    ax.set_ylim(0, 102)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog="python -m grasping.calibrate", description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=100, help="scenes per category (each tried at every noise level)")
    parser.add_argument("--categories", nargs="+", default=list(CATEGORIES), choices=CATEGORIES)
    parser.add_argument("--noise", nargs="+", default=["0", "5mm/5deg", "1cm/10deg", "2cm/20deg"],
                        help="noise levels: 0, 5mm/5deg, 1cm/10deg, ...")
    parser.add_argument("--split", default="test", choices=["train", "test"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="directory for calibration.json and the plot")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    if args.trials < 1:
        parser.error("--trials must be >= 1")
    try:
        noises = [parse_noise(n) for n in args.noise]
    except ValueError as err:
        parser.error(str(err))
    start = time.perf_counter()
    records = run(args.categories, noises, args.trials, args.seed, TrialSceneConfig(split=args.split),
                  progress=not args.no_progress)
    table = summarise(records, args.categories, noises)
    print_table(table, noises)
    summary = {"command": {"trials": args.trials, "categories": args.categories, "noise": args.noise,
                           "split": args.split, "seed": args.seed},
               "wall_time_s": time.perf_counter() - start,
               "mean_grasp_time_s": float(np.mean([r["wall_time"] for r in records])),
               "mean_reset_time_s": float(np.mean([r["reset_time"] for r in records])),
               "results": table}
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "calibration.json").write_text(json.dumps(summary, indent=1))
        with open(args.out / "trials.jsonl", "w") as f:
            for record in records:
                f.write(json.dumps(record) + "\n")
        plot(table, noises, args.out / "success_vs_noise.png")
        print(f"wrote calibration.json, trials.jsonl and success_vs_noise.png to {args.out}")
    return {**summary, "trials": records}


if __name__ == "__main__":
    main()
