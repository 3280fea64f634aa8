"""The ablation table: AP per row with paired bootstrap intervals, differences against row 8 (and
for the rows of one idea, 2-4, against row 1).

Every variant is scored on the same objects (one benchmark run), so one bootstrap draw of the
objects (with replacement, `n_boot` times) is applied to all rows at once: a row's interval is
the 2.5-97.5 % percentile span of its AP over the draws, and its differences against the full
model and against row 1 are taken draw by draw (paired). Protocol `all` (every ground truth
counts). The records may come from one run per variant: the pairing needs the same ground-truth
objects (scene, slot) in every variant's records, which the same scenes and seeds give, and is
refused otherwise. A table of some rows only is written marked partial, naming the missing ones.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from common.atomic import atomic_write, atomic_write_text
from eval.ap import IOU_COLUMNS, POSE_COLUMNS, average_precision, meets, within
from eval.pose_errors import ErrorTable
from studies.ablation.variants import FULL_ROW, ROWS, Variant

BASE_ROW = 1
"""No idea switched on: rows 2, 3 and 4 (one idea each) are also paired against it."""
SINGLE_ROWS = (2, 3, 4)

COLUMNS = ("3D25", "3D50", "10deg5cm", "10deg10cm")
PAPER = {1: (88.1, 46.5, 16.8, 25.4), 2: (93.3, 55.4, 19.8, 29.3), 3: (89.9, 48.5, 18.7, 27.9),
         4: (96.4, 63.2, 21.3, 24.2), 5: (95.5, 75.2, 26.8, 31.0), 6: (93.6, 57.7, 21.6, 28.8),
         7: (93.0, 57.2, 21.1, 31.7), 8: (97.9, 77.4, 34.4, 38.2)}
"""The paper's Table III (mugs of its real test set), row -> COLUMNS."""
ROTATION = "median_rot_err_deg"
"""The median rotation error over the objects (a miss: 180 deg): graded where the 10 deg APs sit at
the floor (not in the paper's table)."""


def aligned_arrays(table: ErrorTable, estimator: str, trials: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(score (N,), has_pred (N,), tp (len(COLUMNS), N)) of `estimator` in the order of `trials`
    (the ground-truth objects); a trial the estimator has no record of is a miss."""
    rows = {table.trial[i]: i for i in np.flatnonzero((table.estimator == estimator) & table.has_gt)}
    index = np.array([rows.get(t, -1) for t in trials])
    have = index >= 0
    pick = np.where(have, index, 0)
    score = np.where(have, table.score[pick], 0.0)
    has_pred = have & table.has_pred[pick]
    tp = np.zeros((len(COLUMNS), len(trials)), bool)
    with np.errstate(invalid="ignore"):
        for c, col in enumerate(COLUMNS):
            if col in IOU_COLUMNS:
                tp[c] = meets(table.iou3d[pick], IOU_COLUMNS[col][1])
            else:
                deg, cm = POSE_COLUMNS[col]
                tp[c] = within(table.rot_err[pick], deg) & within(table.trans_err[pick], cm)
    return score, has_pred, tp & has_pred


def rotation_errors(table: ErrorTable, estimator: str, trials: list) -> np.ndarray:
    """(N,) rotation error in degrees per ground-truth object of `trials`; a miss counts as 180."""
    rows = {table.trial[i]: i for i in np.flatnonzero((table.estimator == estimator) & table.has_gt & table.has_pred)}
    errors = np.array([table.rot_err[rows[t]] if t in rows else 180.0 for t in trials], float)
    return np.where(np.isfinite(errors), errors, 180.0)


def ap_draws(score: np.ndarray, has_pred: np.ndarray, tp: np.ndarray, draws: np.ndarray) -> np.ndarray:
    """AP in percent per column for each row of `draws` (indices into the objects): (D, C)."""
    out = np.empty((len(draws), tp.shape[0]))
    for d, idx in enumerate(draws):
        keep = idx[has_pred[idx]]
        out[d] = 100 * average_precision(score[keep], tp[:, keep], len(idx))
    return out


def interval(values: np.ndarray) -> tuple[float, float]:
    lo, hi = np.percentile(values, [2.5, 97.5])
    return float(lo), float(hi)


def ablation_table(table: ErrorTable, variants: list[Variant], n_boot: int = 1000, seed: int = 0) -> dict:
    """{"objects", "n_boot", "rows": {variant: {column: {ap, lo, hi, diff, diff_lo, diff_hi},
    ROTATION: {median, lo, hi, diff, ...}}}}; `diff*`: paired against the full row of the same seed
    (absent for the full row itself); rows of one idea also get `diff1*`, paired against row 1; a
    row's later seeds get `diff_seed*`, paired against the same row from its first seed (the
    run-to-run spread, on the same objects)."""
    trials = sorted({table.trial[i] for i in np.flatnonzero(table.has_gt)}, key=str)
    if not trials:
        raise ValueError("no ground-truth objects in the ablation records")
    for v in variants:
        own = {table.trial[i] for i in np.flatnonzero(table.has_gt & (table.estimator == f"ablation_{v.name}"))}
        if own != set(trials):
            raise ValueError(f"{v.name} was evaluated on {len(own)} of the {len(trials)} ground-truth objects of the "
                             "ablation records (other scenes or seeds): the rows cannot be paired")
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, len(trials), size=(n_boot, len(trials)))
    identity = np.arange(len(trials))[None]
    point: dict[str, dict[str, float]] = {}      # variant -> column -> value
    boot: dict[str, dict[str, np.ndarray]] = {}  # variant -> column -> (n_boot,) values over the draws
    for v in variants:
        arrays = aligned_arrays(table, f"ablation_{v.name}", trials)
        ap, ap_boot = ap_draws(*arrays, identity)[0], ap_draws(*arrays, draws)
        errors = rotation_errors(table, f"ablation_{v.name}", trials)
        point[v.name] = {**{col: float(ap[c]) for c, col in enumerate(COLUMNS)}, ROTATION: float(np.median(errors))}
        boot[v.name] = {**{col: ap_boot[:, c] for c, col in enumerate(COLUMNS)},
                        ROTATION: np.median(errors[draws], axis=1)}
    first_seed = {row: min(v.seed for v in variants if v.row == row) for row in {v.row for v in variants}}
    rows = {}
    for v in variants:
        against = (("diff", Variant(FULL_ROW, v.seed).name, v.row != FULL_ROW),
                   ("diff1", Variant(BASE_ROW, v.seed).name, v.row in SINGLE_ROWS),
                   ("diff_seed", Variant(v.row, first_seed[v.row]).name, v.seed != first_seed[v.row]))
        cells = {}
        for col in (*COLUMNS, ROTATION):
            lo, hi = interval(boot[v.name][col])
            cell = {"median" if col == ROTATION else "ap": point[v.name][col], "lo": lo, "hi": hi}
            for prefix, other, applies in against:
                if applies and other in boot:
                    d_lo, d_hi = interval(boot[v.name][col] - boot[other][col])
                    cell.update({prefix: point[v.name][col] - point[other][col], f"{prefix}_lo": d_lo, f"{prefix}_hi": d_hi})
            cells[col] = cell
        rows[v.name] = cells
    return {"objects": len(trials), "n_boot": n_boot, "columns": list(COLUMNS), "rows": rows}


def spread(result: dict, variants: list[Variant]) -> dict:
    """Run-to-run spread: per row trained from more than one seed, the range over its seeds of each
    AP and of the median rotation error."""
    by_row: dict[int, list[str]] = {}
    for v in variants:
        by_row.setdefault(v.row, []).append(v.name)
    value = lambda name, col: result["rows"][name][col]["median" if col == ROTATION else "ap"]  # noqa: E731
    return {str(row): {col: max(value(n, col) for n in names) - min(value(n, col) for n in names)
                       for col in (*COLUMNS, ROTATION)}
            for row, names in by_row.items() if len(names) > 1}


def _diff(cell: dict, key: str = "diff") -> str:
    return f"{cell[key]:+.1f} [{cell[f'{key}_lo']:+.1f}, {cell[f'{key}_hi']:+.1f}]" if key in cell else "–"


def markdown(result: dict, variants: list[Variant], budget: dict) -> str:
    """The table beside the paper's: AP [95 % interval] and the paired difference to row 8 per cell,
    the median rotation error, and the single-idea rows paired against row 1."""
    mark = lambda on: "✓" if on else "–"  # noqa: E731
    missing = result.get("missing", [])
    partial = [f"**Partial**: {len(missing)} variant(s) not evaluated yet: {', '.join(missing)}.", ""] if missing else []
    lines = ["# Ablation (the paper's Table III): StereoPose variants on the same test mugs", "", *partial,
             f"{result['objects']} test mugs, {result['n_boot']} paired bootstrap draws of the objects. Budget per "
             f"variant: {budget['steps']} steps x {budget['batch_size']} from scratch on `{budget['data']}`, "
             f"preset `{budget['config']}`, {budget['threads']} thread(s). A = back-view NOCS, B = parallax "
             "attention, C = epipolar loss. Cells: AP [95 % interval]; Δ8: paired difference against row 8 "
             "of the same seed [95 % interval]; paper: its Table III; rot°: the median rotation error over the "
             "objects (a miss counts as 180°; not in the paper).", "",
             "| variant | A | B | C | " + " | ".join(f"{c} | Δ8 | paper" for c in COLUMNS) + " | rot° | Δ8 |",
             "|---|---|---|---|" + "---:|---:|---:|" * len(COLUMNS) + "---:|---:|"]
    for v in variants:
        cells = result["rows"][v.name]
        parts = []
        for c, col in enumerate(COLUMNS):
            x = cells[col]
            parts.append(f"{x['ap']:.1f} [{x['lo']:.1f}, {x['hi']:.1f}] | {_diff(x)} | {PAPER[v.row][c]:.1f}")
        x = cells[ROTATION]
        parts.append(f"{x['median']:.1f} [{x['lo']:.1f}, {x['hi']:.1f}] | {_diff(x)}")
        lines.append(f"| {v.name} | " + " | ".join(mark(s) for s in ROWS[v.row]) + " | " + " | ".join(parts) + " |")
    lines += _paired_section(result, variants, "diff1", "Each idea alone against row 1 of the same seed")
    runs = result.get("spread", {})
    if runs:
        lines += ["", "Run-to-run spread (range over seeds): " + "; ".join(
            f"row {row}: " + ", ".join(f"{c} {d:.1f}" for c, d in cols.items()) for row, cols in runs.items())]
    lines += _paired_section(result, variants, "diff_seed", "The same row from another seed, paired against its "
                             "first seed")
    return "\n".join(lines) + "\n"


def _paired_section(result: dict, variants: list[Variant], key: str, title: str) -> list[str]:
    """A table of the `key` paired differences of the variants that have them (none: no lines)."""
    having = [v for v in variants if key in result["rows"][v.name]["10deg5cm"]]
    if not having:
        return []
    lines = ["", f"{title} (paired difference [95 % interval]):", "",
             "| variant | " + " | ".join(COLUMNS) + " | rot° |", "|---|" + "---:|" * (len(COLUMNS) + 1)]
    for v in having:
        cells = result["rows"][v.name]
        lines.append(f"| {v.name} | " + " | ".join(_diff(cells[col], key) for col in (*COLUMNS, ROTATION)) + " |")
    return lines


def plot(result: dict, variants: list[Variant], path: Path) -> Path:
    """Grouped bars: per column, each variant's AP with its interval, the paper's value as a dot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(COLUMNS), figsize=(4 * len(COLUMNS), 3.6), sharey=True)
    x = np.arange(len(variants))
    for ax, col in zip(axes, COLUMNS):
        ap = np.array([result["rows"][v.name][col]["ap"] for v in variants])
        err = np.array([[ap[i] - result["rows"][v.name][col]["lo"], result["rows"][v.name][col]["hi"] - ap[i]]
                        for i, v in enumerate(variants)]).T
        ax.bar(x, ap, yerr=err, capsize=2, color=["tab:blue" if v.row == FULL_ROW else "tab:gray" for v in variants])
        ax.plot(x, [PAPER[v.row][COLUMNS.index(col)] for v in variants], "o", color="tab:red", label="paper")
        ax.set_xticks(x, [v.name.replace("_seed", "\ns") for v in variants], fontsize=7)
        ax.set_title(col)
        ax.set_ylim(0, 100)
    axes[0].set_ylabel("AP (%)")
    axes[0].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return path


def write_table(result: dict, variants: list[Variant], budget: dict, out: Path,
                missing: tuple[str, ...] = ()) -> list[Path]:
    """ablation.json, ablation.md and ablation.png of the rows of `variants`; `missing`: the
    variants of the plan not evaluated yet (the table is then marked partial)."""
    result = {**result, "spread": spread(result, variants), "budget": budget, "paper": PAPER,
              "partial": bool(missing), "missing": list(missing)}
    return [atomic_write_text(out / "ablation.json", json.dumps(result, indent=1) + "\n"),
            atomic_write_text(out / "ablation.md", markdown(result, variants, budget)),
            plot(result, variants, out / "ablation.png")]
