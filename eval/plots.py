"""NOCS-style AP curves: three panels, "3D IoU" (0–100 %), "Rotation" (0–60°), "Translation"
(0–10 cm), AP (%) on the y axis, one line per category plus their dashed mean. The rotation
panel leaves translation unconstrained and the translation panel rotation, as in the NOCS code.
The IoU panel uses the NOCS-protocol `3D` IoU (per axis)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from common.atomic import atomic_savefig  # noqa: E402

PANELS = (("iou3d", "iou", "3D IoU", "IoU threshold (%)", 100.0, (0, 100)),
          ("rotation", "degrees", "Rotation", "rotation threshold (°)", 1.0, (0, 60)),
          ("translation", "cm", "Translation", "translation threshold (cm)", 1.0, (0, 10)))
"""(curve kind, thresholds key, title, x label, x scale, x range)"""


def _axes(title: str):
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    fig.suptitle(title)
    for ax, (_, _, name, xlabel, _, xlim) in zip(axes, PANELS):
        ax.set_title(name)
        ax.set_xlabel(xlabel)
        ax.set_xlim(*xlim)
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("AP (%)")
    return fig, axes


def save_figure(fig, path, dpi: int = 100) -> Path:
    """Lay out `fig`, write it atomically to `path` (parents created) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    try:
        atomic_savefig(fig, path, dpi=dpi)
    finally:
        plt.close(fig)
    return path


def plot_curves(per_category: dict, thresholds: dict, path, title: str = "") -> Path:
    """One estimator: `per_category` = {category: {kind: AP% per threshold}} (curves.json layout)."""
    fig, axes = _axes(title)
    for ax, (kind, tkey, _, _, scale, _) in zip(axes, PANELS):
        x = np.asarray(thresholds[tkey]) * scale
        curves = []
        for cat, c in per_category.items():
            y = np.asarray(c[kind], float)
            curves.append(y)
            ax.plot(x, y, label=cat)
        if curves:
            ax.plot(x, np.mean(curves, axis=0), "k--", label="mean")
    axes[-1].legend(loc="lower right")
    return save_figure(fig, path)


def plot_mean_curves(curves: dict, path, title: str = "mean AP over categories") -> Path:
    """All estimators of a curves.json dict: one line each, the mean over its categories."""
    fig, axes = _axes(title)
    thresholds = curves["thresholds"]
    for est, per_cat in curves["estimators"].items():
        if not per_cat:
            continue
        for ax, (kind, tkey, _, _, scale, _) in zip(axes, PANELS):
            ax.plot(np.asarray(thresholds[tkey]) * scale, np.mean([c[kind] for c in per_cat.values()], axis=0),
                    label=est)
    axes[-1].legend(loc="lower right")
    return save_figure(fig, path)
