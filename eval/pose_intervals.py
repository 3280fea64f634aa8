"""95 % intervals of Table I cells that resample test instances and scenes, not only objects.

An evaluated object is one instance (category, split, index) dropped in one scene. Instances
recur across scenes and a scene holds several instances, so the two are crossed, and sparsely:
most (instance, scene) cells hold one object. Three bootstraps are drawn from the same
replicate draws (`ReplicateWeights`): instances only (each category's instances drawn with
replacement, as many as it has), scenes only, and both (a record's weight is the product of its
instance's and its scene's draw counts: the pigeonhole bootstrap). Under the model
cell = μ + instance effect + scene effect + object noise, their variances are

    V_instances ≈ I + E,   V_scenes ≈ S + E,   V_both ≈ I + S + 3E

(I = σ²_instance / m, S = σ²_scene / s, E = σ²_object / n: the product weights count the object
noise three times over a sparse crossed design), so the cell's variance I + S + E is estimated
as 2 (V_instances + V_scenes) − V_both, with each part kept ≥ 0 (`variance_components`). The interval is the estimate ± z·√(that variance), clipped to
[0, 100]. Spurious predictions (no ground truth, no instance) take their scene's weight only.
Every estimator sees the same draws. A cell is recomputed on weighted records exactly as
`eval.score` computes it on replicated ones (weighted precision and recall, tied scores one
block): protocol `all` only. docs/benchmark.md §Intervals states the method.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm

from eval.ap import IOU_COLUMNS, POSE_COLUMNS, meets, within

INTERVAL_COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm", "recall_10deg5cm")
"""Table I columns that get an interval (AP in percent, and the 10°5cm recall)."""
MODES = ("both", "instances", "scenes")
"""The three bootstraps: what each replicate resamples."""


@dataclass(frozen=True)
class BootstrapConfig:
    """How many replicates, at which confidence, from which seed."""

    n_boot: int = 1000
    confidence: float = 0.95
    seed: int = 0
    max_work: int = 10_000_000
    """Replicates × records at most: a larger input gets fewer replicates (`replicates`), never
    fewer than `min_boot`, so that scoring 100 000 records stays fast."""
    min_boot: int = 200

    def replicates(self, n_records: int) -> int:
        """The replicates drawn for `n_records` records: n_boot, fewer past max_work."""
        return int(min(self.n_boot, max(self.min_boot, self.max_work // max(1, n_records))))

    def __post_init__(self) -> None:
        if not isinstance(self.n_boot, int) or self.n_boot < 10:
            raise ValueError(f"n_boot must be an integer >= 10, got {self.n_boot!r}")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"confidence must be in (0, 1), got {self.confidence!r}")


def _draw(labels: np.ndarray, strata: np.ndarray, n_boot: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(counts (n_boot, U + 1), index (N,)): each of the U distinct non-empty labels of `labels`
    (N,) is drawn with replacement as many times as its stratum has distinct labels; entry i's
    count is counts[:, index[i]], and empty labels ('') index the last column, all ones."""
    units, index = np.unique(labels, return_inverse=True)
    counts = np.ones((n_boot, len(units) + 1), np.float32)  # integer counts: exact in float32
    empty = np.flatnonzero(units == "")
    unit_strata = np.empty(len(units), dtype=strata.dtype)
    unit_strata[index] = strata
    for stratum in np.unique(unit_strata):
        members = np.flatnonzero((unit_strata == stratum) & (units != ""))
        if len(members):
            counts[:, members] = rng.multinomial(len(members), np.full(len(members), 1.0 / len(members)), size=n_boot)
    index = np.where(np.isin(index, empty), len(units), index)
    return counts, index


@dataclass
class ReplicateWeights:
    """Draw counts of the instance and scene bootstraps: per label (n_boot, labels + 1) and the
    label index of every record (N,)."""

    instance_counts: np.ndarray
    instance_index: np.ndarray
    scene_counts: np.ndarray
    scene_index: np.ndarray

    @classmethod
    def draw(cls, scene, instance, category, config: BootstrapConfig) -> "ReplicateWeights":
        """Draws for records with these `scene`, `instance` ('' where none) and `category` labels
        (N,): instances within each category, scenes over all records."""
        scene, instance, category = (np.asarray(x, dtype=str) for x in (scene, instance, category))
        rng = np.random.default_rng(config.seed)
        n_boot = config.replicates(len(scene))
        instance_counts, instance_index = _draw(instance, category, n_boot, rng)
        scene_counts, scene_index = _draw(scene, np.zeros(len(scene), dtype=str), n_boot, rng)
        return cls(instance_counts, instance_index, scene_counts, scene_index)

    def mode(self, mode: str, rows: np.ndarray) -> np.ndarray:
        """(n_boot, len(rows)) weights of the records `rows` under one of `MODES`."""
        if mode not in MODES:
            raise ValueError(f"unknown bootstrap mode {mode!r}; expected one of {', '.join(MODES)}")
        out = np.ones((self.scene_counts.shape[0], len(rows)), np.float32)
        if mode in ("both", "instances"):
            out *= self.instance_counts[:, self.instance_index[rows]]
        if mode in ("both", "scenes"):
            out *= self.scene_counts[:, self.scene_index[rows]]
        return out


def weighted_ap(scores: np.ndarray, tp: np.ndarray, pred_weights: np.ndarray, n_gt: np.ndarray) -> np.ndarray:
    """VOC all-point AP (fractions) of ranked predictions under B weightings: `scores` (N,), `tp`
    (N,) booleans or (T, N) with one row per threshold, `pred_weights` (B, N), `n_gt` (B,) the
    weighted ground-truth counts; returns (B,) or (T, B). With integer weights it is
    `eval.ap.average_precision` on the records repeated that often (tied scores one block); NaN
    where n_gt is 0."""
    rows = np.atleast_2d(np.asarray(tp, bool))
    n_gt = np.asarray(n_gt, float)
    out = np.full((len(rows), len(n_gt)), np.nan)
    ok = n_gt > 0
    if len(scores) == 0:
        out[:, ok] = 0.0
    else:
        scores = np.asarray(scores, float)
        order = np.argsort(-scores, kind="stable")
        ranked = scores[order]
        block_end = np.flatnonzero(np.r_[ranked[1:] != ranked[:-1], True])
        w = pred_weights[ok][:, order]
        cw = np.cumsum(w, axis=1)[:, block_end]
        undrawn = cw <= 0  # a block no replicate record fell in is no point of the curve
        cw[undrawn] = 1.0
        for t, hits in enumerate(rows[:, order]):
            ctp = np.cumsum(w * hits, axis=1)[:, block_end]
            precision = ctp / cw
            precision[undrawn] = 0.0
            envelope = np.maximum.accumulate(precision[:, ::-1], axis=1)[:, ::-1]
            gained = np.diff(ctp, axis=1, prepend=0)
            out[t, ok] = np.einsum("ij,ij->i", gained, envelope) / n_gt[ok]
    return out[0] if np.ndim(tp) == 1 else out


def _hits(table, rows: np.ndarray, column: str) -> np.ndarray:
    """(len(rows),) booleans: the records `rows` meet `column`'s threshold (NaN errors do not)."""
    with np.errstate(invalid="ignore"):
        if column in IOU_COLUMNS:
            kind, threshold = IOU_COLUMNS[column]
            return meets((table.iou3d if kind == "iou3d" else table.oiou)[rows], threshold)
        deg, cm = POSE_COLUMNS["10deg5cm" if column == "recall_10deg5cm" else column]
        return within(table.rot_err[rows], deg) & within(table.trans_err[rows], cm)


def category_replicates(table, weights: ReplicateWeights, mode: str, sel: np.ndarray) -> dict[str, np.ndarray]:
    """{column: (n_boot,) fractions} of the records `sel` (one estimator, one category) of the
    `eval.pose_errors.ErrorTable` `table` under one bootstrap `mode`: AP, or the 10°5cm recall;
    NaN in a replicate that drew no ground truth. Empty without ground truth."""
    gt = np.flatnonzero(sel & table.has_gt)
    if not len(gt):
        return {}
    w_gt = weights.mode(mode, gt)
    n_gt = w_gt.sum(axis=1)
    rows = np.flatnonzero(sel & table.has_pred)
    w_rows = weights.mode(mode, rows)
    hit = table.has_pred[gt] & _hits(table, gt, "recall_10deg5cm")
    out = {"recall_10deg5cm": np.divide(w_gt @ hit.astype(w_gt.dtype), n_gt, out=np.full(len(n_gt), np.nan),
                                        where=n_gt > 0)}
    ap_columns = [c for c in INTERVAL_COLUMNS if c != "recall_10deg5cm"]
    tp = np.stack([_hits(table, rows, c) for c in ap_columns]) if len(rows) else np.zeros((len(ap_columns), 0), bool)
    for column, ap in zip(ap_columns, weighted_ap(table.score[rows], tp, w_rows, n_gt)):
        out[column] = ap
    return out


def split_replicates(per_category: dict[str, dict[str, np.ndarray]], categories) -> dict[str, np.ndarray]:
    """{column: (n_boot,) percent}: the mean over `categories` of their `category_replicates`
    (those with ground truth), as `eval.score` forms a split row from per-category APs."""
    present = [per_category[c] for c in categories if per_category.get(c)]
    out = {}
    for column in INTERVAL_COLUMNS:
        values = [p[column] for p in present if column in p]
        if values:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # a replicate that drew no ground truth
                out[column] = 100.0 * np.nanmean(np.stack(values), axis=0)
    return out


def variance_components(v_both: float, v_instances: float, v_scenes: float) -> dict[str, float]:
    """{instance, scene, object, total} variance of a cell from its three bootstrap variances (see
    the module docstring): object = V_both − V_instances − V_scenes, clipped to [0, min(V_instances,
    V_scenes)]; instance = V_instances − object; scene = V_scenes − object; total = their sum,
    2 (V_instances + V_scenes) − V_both where nothing is clipped."""
    v_instances, v_scenes = max(0.0, v_instances), max(0.0, v_scenes)
    obj = min(max(0.0, v_both - v_instances - v_scenes), v_instances, v_scenes)
    parts = {"instance": v_instances - obj, "scene": v_scenes - obj, "object": obj}
    return {**parts, "total": parts["instance"] + parts["scene"] + obj}


def replicate_variances(replicates: dict[str, dict[str, np.ndarray]]) -> dict[str, dict[str, float]]:
    """{column: {mode: variance}} from {mode: {column: (n_boot,) values}} (finite values only)."""
    out: dict[str, dict[str, float]] = {}
    for mode, columns in replicates.items():
        for column, values in columns.items():
            finite = values[np.isfinite(values)]
            out.setdefault(column, {})[mode] = float(np.var(finite, ddof=1)) if len(finite) > 1 else 0.0
    return out


def intervals(variances: dict[str, dict[str, float]], estimates: dict, confidence: float) -> dict[str, dict]:
    """{column: {low, high, half_width}} (percent, clipped to [0, 100]) around `estimates` {column:
    percent} from `replicate_variances`; columns without a finite estimate are left out."""
    z = float(norm.ppf(0.5 + confidence / 2))
    out = {}
    for column, v in variances.items():
        estimate = estimates.get(column)
        if estimate is None or not np.isfinite(estimate):
            continue
        half = z * float(np.sqrt(variance_components(v["both"], v["instances"], v["scenes"])["total"]))
        out[column] = {"low": max(0.0, estimate - half), "high": min(100.0, estimate + half), "half_width": half}
    return out


class IntervalScorer:
    """Intervals of every (estimator, split) row of one scoring: the replicate draws are made once
    and each (estimator, category) is bootstrapped once, whatever the splits that contain it."""

    def __init__(self, table, scene, instance, config: BootstrapConfig):
        self.table, self.config = table, config
        self.weights = ReplicateWeights.draw(scene, instance, table.category, config)
        self.n_boot = self.weights.scene_counts.shape[0]
        """The replicates drawn (`BootstrapConfig.replicates`)."""
        self._cache: dict[tuple[str, str], dict[str, dict[str, np.ndarray]]] = {}

    def _category(self, estimator: str, category: str) -> dict[str, dict[str, np.ndarray]]:
        key = (estimator, category)
        if key not in self._cache:
            sel = (self.table.estimator == estimator) & (self.table.category == category)
            self._cache[key] = {mode: category_replicates(self.table, self.weights, mode, sel) for mode in MODES}
        return self._cache[key]

    def replicates(self, estimator: str, categories) -> dict[str, dict[str, np.ndarray]]:
        """{mode: {column: (n_boot,) percent}} of one estimator's row over `categories`."""
        per = {c: self._category(estimator, c) for c in categories}
        return {mode: split_replicates({c: per[c][mode] for c in categories}, categories) for mode in MODES}

    def row(self, estimator: str, categories, estimates: dict) -> dict[str, dict]:
        """`intervals` of one estimator's row over `categories` around its `estimates`."""
        return intervals(replicate_variances(self.replicates(estimator, categories)), estimates,
                         self.config.confidence)
