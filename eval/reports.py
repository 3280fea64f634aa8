"""Benchmark pictures: grasp success per estimator and category, and qualitative sheets."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from assets import CATEGORIES
from envs.camera import project
from eval.plots import save_figure
from eval.stats import wilson_interval


def grasp_bar_chart(records: list[dict], path: Path) -> Path | None:
    """Grouped bars of grasp success (with Wilson 95 % intervals) per estimator and category."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trials = [r for r in records if r["gt"] is not None and r["grasp"] is not None]
    if not trials:
        return None
    estimators = list(dict.fromkeys(r["estimator"] for r in trials))
    categories = [c for c in CATEGORIES if any(r["category"] == c for r in trials)]
    width = 0.8 / len(estimators)
    fig, ax = plt.subplots(figsize=(2.0 + 2.0 * len(categories), 4.0))
    for k, est in enumerate(estimators):
        rates, low, high = [], [], []
        for c in categories:
            outcomes = [r["grasp"]["success"] for r in trials if r["estimator"] == est and r["category"] == c]
            n, s = len(outcomes), int(sum(outcomes))
            lo, hi = wilson_interval(s, n) if n else (np.nan, np.nan)
            rate = s / n if n else np.nan
            rates.append(100 * rate)
            low.append(100 * max(rate - lo, 0.0))  # matplotlib refuses negative error bars
            high.append(100 * max(hi - rate, 0.0))
        x = np.arange(len(categories)) + (k - (len(estimators) - 1) / 2) * width
        ax.bar(x, rates, width, yerr=[low, high], capsize=3, label=est)
    ax.set_xticks(np.arange(len(categories)), categories)
    ax.set_ylabel("grasp success (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Grasp success per estimator (95 % Wilson intervals)")
    ax.legend(fontsize=8, ncol=min(4, len(estimators)), loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
    return save_figure(fig, path, dpi=110)


def _box_edges(R: np.ndarray, t: np.ndarray, extents: np.ndarray) -> np.ndarray:
    """(12, 2, 3) camera-frame segments of an oriented box."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    corners = (signs * np.asarray(extents) / 2) @ np.asarray(R).T + np.asarray(t)
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8) if np.sum(signs[a] != signs[b]) == 1]
    return np.array([[corners[a], corners[b]] for a, b in pairs])


def qualitative_sheet(sheet: dict, path: Path) -> Path:
    """Left image with every estimator's projected 3D boxes (ground truth dashed white), the sensor
    depth, and StereoPose's predicted front/back NOCS points when its extras carry them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from envs.visualize import colorize_depth

    K = np.asarray(sheet["K"])
    nocs = [(n, e) for n, per in sheet["extras"].items() for e in per.values() if "nocs_uv" in e]
    panels = 2 + (2 if nocs else 0)
    fig, axes = plt.subplots(1, panels, figsize=(4.2 * panels, 3.6))
    ax = axes[0]
    ax.imshow(sheet["left_rgb"])
    colours = plt.get_cmap("tab10")
    I = np.eye(4)
    for obj in sheet["truth"]:
        for seg in _box_edges(obj["R"], obj["t"], obj["extents"]):
            uv = project(K, I, seg)
            ax.plot(uv[:, 0], uv[:, 1], "w--", lw=0.8)
    for k, (name, per) in enumerate(sheet["poses"].items()):
        for j, pose in enumerate(per.values()):
            for seg in _box_edges(pose["R"], pose["t"], pose["extents"]):
                uv = project(K, I, seg)
                label = name if j == 0 and seg is not None else None
                ax.plot(uv[:, 0], uv[:, 1], color=colours(k), lw=1.0, label=label)
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=6, loc="lower right")
    ax.set_title(f"{sheet['scene']}: boxes (ground truth dashed)", fontsize=9)
    axes[1].imshow(colorize_depth(sheet["depth"]))
    axes[1].set_title("sensor depth (black = no reading)", fontsize=9)
    if nocs:
        h, w = sheet["left_rgb"].shape[:2]
        for panel, key in ((2, "nocs_front"), (3, "nocs_back")):
            canvas = np.zeros((h, w, 3))
            for _, extras in nocs:
                uv = np.round(np.asarray(extras["nocs_uv"])).astype(int)
                ok = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h)
                canvas[uv[ok, 1], uv[ok, 0]] = np.clip(np.asarray(extras[key])[ok], 0, 1)
            axes[panel].imshow(canvas)
            axes[panel].set_title(f"{nocs[0][0]}: predicted {key.split('_')[1]} NOCS", fontsize=9)
    for a in axes:
        a.axis("off")
    return save_figure(fig, path, dpi=110)
