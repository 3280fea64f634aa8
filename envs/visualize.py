"""Colour images of depth, masks and NOCS maps, and labelled contact sheets."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def colorize_depth(depth: np.ndarray, near: float | None = None, far: float | None = None) -> np.ndarray:
    """(H, W, 3) uint8 turbo-coloured depth; missing readings (0) are black."""
    import matplotlib

    valid = depth > 0
    if not valid.any():
        return np.zeros((*depth.shape, 3), np.uint8)
    near = float(np.percentile(depth[valid], 1)) if near is None else near
    far = float(np.percentile(depth[valid], 99)) if far is None else far
    t = np.clip((depth - near) / max(far - near, 1e-6), 0, 1)
    rgb = (matplotlib.colormaps["turbo"](t)[..., :3] * 255).astype(np.uint8)
    rgb[~valid] = 0
    return rgb


def colorize_mask(mask: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 with a distinct colour per instance id, black background."""
    import matplotlib

    colours = (np.array(matplotlib.colormaps["tab10"].colors) * 255).astype(np.uint8)
    out = colours[(mask.astype(int) - 1) % 10]
    out[mask == 0] = 0
    return out


def nocs_image(nocs: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 NOCS map (x, y, z -> r, g, b)."""
    return (np.clip(nocs, 0, 1) * 255).astype(np.uint8)


def contact_sheet(panels: list[tuple[str, np.ndarray]], path: Path, columns: int = 4, title: str = "") -> None:
    """Save labelled images (RGB uint8 or grey) in a grid as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = (len(panels) + columns - 1) // columns
    h, w = panels[0][1].shape[:2]
    fig, axes = plt.subplots(rows, columns, figsize=(columns * 4, rows * 4 * h / w + 0.4), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, (name, img) in zip(axes.flat, panels):
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None, vmin=0, vmax=255 if img.dtype == np.uint8 else None)
        ax.set_title(name, fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
