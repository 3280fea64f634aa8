"""Depth accuracy on object pixels, as in the paper's Table II (depth before/after completion).

Metrics over the pixels of an object mask that have a ground-truth depth: RMSE and MAE (metres),
REL = mean |d − d*| / d*, and δ<1.05 / δ<1.10 / δ<1.25 = the fraction of pixels with
max(d / d*, d* / d) below the bound. Missing readings (d = 0, or non-finite) count as depth 0
by default, as in the paper's "Original" row (a raw sensor's holes are part of its error), so
they add |d*| to the errors and never meet a δ bound; `missing="ignore"` leaves them out.
`coverage` is the fraction of object pixels with a reading. Pixels are pooled over every image
added (not a mean of per-image means).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DELTAS = (1.05, 1.10, 1.25)


@dataclass
class DepthStats:
    """Running sums for depth metrics; `add` images, then read `metrics()`."""

    missing: str = "zero"
    """"zero": a missing reading counts as depth 0; "ignore": it is left out of the errors."""
    n: int = 0
    n_valid: int = 0
    sq: float = 0.0
    abs: float = 0.0
    rel: float = 0.0
    within: tuple = (0, 0, 0)

    def __post_init__(self) -> None:
        if self.missing not in ("zero", "ignore"):
            raise ValueError(f"missing must be 'zero' or 'ignore', got {self.missing!r}")

    def add(self, pred, gt, mask=None) -> "DepthStats":
        """Add one image (or a stack): `pred`, `gt` depth (m) and an optional boolean object mask."""
        pred = np.asarray(pred, float)
        gt = np.asarray(gt, float)
        if pred.shape != gt.shape:
            raise ValueError(f"pred {pred.shape} and gt {gt.shape} differ in shape")
        sel = np.isfinite(gt) & (gt > 0)
        if mask is not None:
            mask = np.asarray(mask, bool)
            if mask.shape != gt.shape:
                raise ValueError(f"mask {mask.shape} and gt {gt.shape} differ in shape")
            sel &= mask
        d, g = pred[sel], gt[sel]
        has = np.isfinite(d) & (d > 0)
        self.n += int(g.size)
        self.n_valid += int(has.sum())
        if self.missing == "ignore":
            d, g = d[has], g[has]
        else:
            d = np.where(has, d, 0.0)
        err = d - g
        self.sq += float(np.sum(err ** 2))
        self.abs += float(np.sum(np.abs(err)))
        self.rel += float(np.sum(np.abs(err) / g))
        with np.errstate(divide="ignore"):
            ratio = np.where(d > 0, np.maximum(d / g, g / np.where(d > 0, d, 1.0)), np.inf)
        self.within = tuple(w + int(np.sum(ratio < t)) for w, t in zip(self.within, DELTAS))
        return self

    def metrics(self) -> dict:
        """{rmse, mae, rel, delta_1.05, delta_1.10, delta_1.25, coverage, n_pixels}; NaN without pixels."""
        m = self.n if self.missing == "zero" else self.n_valid
        nan = float("nan")
        out = {"rmse": float(np.sqrt(self.sq / m)) if m else nan,
               "mae": self.abs / m if m else nan,
               "rel": self.rel / m if m else nan}
        for t, w in zip(DELTAS, self.within):
            out[f"delta_{t:.2f}"] = w / m if m else nan
        out["coverage"] = self.n_valid / self.n if self.n else nan
        out["n_pixels"] = m
        return out


def depth_metrics(pred, gt, mask=None, missing: str = "zero") -> dict:
    """Depth metrics of one image or a stack of images (pixels pooled); see the module docstring."""
    return DepthStats(missing=missing).add(pred, gt, mask).metrics()
