"""Loss logging for training: running means, a JSON-lines log and a loss-curve PNG.

Each log line is {"step", "epoch", "lr", "time_s", "kind": "train" | "val", <loss terms>...}.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from common.atomic import atomic_savefig, atomic_write_text  # noqa: E402



class RunningMeans:
    """Accumulates scalar loss terms between log lines."""

    def __init__(self) -> None:
        self.sums: dict[str, float] = {}
        self.count = 0

    def add(self, terms: dict[str, float]) -> None:
        for k, v in terms.items():
            self.sums[k] = self.sums.get(k, 0.0) + float(v)
        self.count += 1

    def means(self) -> dict[str, float]:
        return {k: v / max(self.count, 1) for k, v in self.sums.items()}

    def reset(self) -> None:
        self.sums, self.count = {}, 0


def append_log(path: str | Path, record: dict) -> None:
    """Append one JSON line to the loss log."""
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")


def read_log(path: str | Path) -> list[dict]:
    """All records of a loss log ([] when it does not exist)."""
    path = Path(path)
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def truncate_log(path: str | Path, max_step: int) -> None:
    """Drop records after `max_step` (used on resume, so the log matches the checkpoint)."""
    records = [r for r in read_log(path) if r["step"] <= max_step]
    atomic_write_text(path, "".join(json.dumps(r) + "\n" for r in records))


def plot_loss_curve(log_path: str | Path, png_path: str | Path, title: str, terms: tuple[str, ...]) -> None:
    """Plot each loss term present in the log (train solid, val dashed) against the step, to a PNG."""
    records = read_log(log_path)
    terms = [t for t in terms if any(t in r for r in records)]
    cols = min(3, max(len(terms), 1))
    rows = max(1, -(-len(terms) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
    for ax in axes.flat[len(terms):]:
        ax.axis("off")
    for ax, term in zip(axes.flat, terms):
        for kind, style in (("train", "-"), ("val", "--")):
            points = [(r["step"], r[term]) for r in records if r.get("kind") == kind and term in r]
            if points:
                steps, values = zip(*points)
                ax.plot(steps, values, style, label=kind)
        ax.set_title(term)
        ax.set_xlabel("step")
        if all(r.get(term, 1.0) > 0 for r in records if term in r):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    try:
        atomic_savefig(fig, png_path, dpi=100)
    finally:
        plt.close(fig)
