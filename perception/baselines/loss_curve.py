"""Loss-curve PNG of a JSON-lines loss log (StereoPose's log format), for any set of terms."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from perception.stereopose.train_log import read_log  # noqa: E402


def plot_terms(log_path: str | Path, png_path: str | Path, terms: tuple[str, ...], title: str) -> None:
    """One panel per term present in the log (train solid, val dashed) against the step."""
    records = read_log(log_path)
    present = [t for t in terms if any(t in r for r in records)]
    cols = min(3, max(len(present), 1))
    rows = max(1, -(-len(present) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
    for ax in axes.flat[len(present):]:
        ax.axis("off")
    for ax, term in zip(axes.flat, present):
        for kind, style in (("train", "-"), ("val", "--")):
            points = [(r["step"], r[term]) for r in records if r.get("kind") == kind and term in r]
            if points:
                steps, values = zip(*points)
                ax.plot(steps, values, style, label=kind)
        ax.set_title(term)
        ax.set_xlabel("step")
        if all(r[term] > 0 for r in records if term in r):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(png_path, dpi=100)
    plt.close(fig)
