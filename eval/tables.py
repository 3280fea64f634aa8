"""Text and markdown tables of scored metrics (the layout of the paper's Table I, extended)."""
from __future__ import annotations

import math

SPLIT_TITLES = {"bottle": "Bottle", "bottle_cup": "Bottle and Cup", "mug": "Mug", "all": "All categories"}

PROTOCOL_NOTES = {
    "all": "protocol `all`: every ground truth and every prediction counts; each record's prediction "
           "is judged against its own ground truth (misses lower recall, spurious predictions are false "
           "positives)",
    "nocs": "protocol `nocs`: the NOCS evaluation code's rule; predictions, by descending score, match "
            "any same-category object of their scene greedily; pose columns count only the pairs matched "
            "at 3D IoU > 0.1 (a wild prediction and the object it missed leave them), so they can be set "
            "beside published NOCS/SPD/SGPA/StereoPose tables",
}
"""How each scoring protocol counts (eval.score), printed under every report."""

POSE_HEADERS = [("3D25", "3D25"), ("3D50", "3D50"), ("10deg5cm", "10°5cm"), ("10deg10cm", "10°10cm"),
                ("recall_10deg5cm", "R10°5cm"), ("3D75", "3D75"), ("5deg2cm", "5°2cm"), ("5deg5cm", "5°5cm"),
                ("10deg2cm", "10°2cm"),
                ("oIoU25", "oIoU25"), ("oIoU50", "oIoU50"), ("rot_err_deg", "rot°"), ("trans_err_cm", "trans cm"),
                ("n_gt", "n_gt"), ("n_pred", "n_pred")]
"""(metrics.json column, printed header): the paper's headline columns first."""


def _num(v, digits: int = 1) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}f}"


def format_table(headers: list[str], rows: list[list[str]], markdown: bool = False) -> str:
    """Align `rows` of strings under `headers`: plain text (first column left-aligned, the rest
    right-aligned) or a GitHub markdown table."""
    if markdown:
        lines = ["| " + " | ".join(headers) + " |", "|" + "|".join(["---"] + ["---:"] * (len(headers) - 1)) + "|"]
        return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(headers)]
    fmt = lambda cells: "  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([fmt(headers), "  ".join("-" * w for w in widths)] + [fmt(r) for r in rows])


def grasp_cell(g: dict | None) -> str:
    """'83.3% [61.2, 94.2] n=18' (rate and Wilson 95 % interval in percent), '-' without grasps."""
    if not g:
        return "-"
    return f"{100 * g['success_rate']:.1f}% [{100 * g['ci_low']:.1f}, {100 * g['ci_high']:.1f}] n={g['n']}"


def latency_cell(lat: dict | None) -> str:
    """'mean / median' seconds per record, '-' when not measured."""
    if not lat or not lat.get("n"):
        return "-"
    return f"{lat['mean_s']:.3g} / {lat['median_s']:.3g}"


def split_table(metrics: dict, split: str, markdown: bool = False) -> str:
    """One row per estimator of `split`: pose columns, grasp success, latency (mean / median s)."""
    rows = []
    latency = metrics.get("latency", {}).get(split, {})
    for est, m in metrics["splits"].get(split, {}).items():
        rows.append([est] + [_num(m.get(key), 2 if key.endswith(("_deg", "_cm")) else 1) for key, _ in POSE_HEADERS]
                    + [grasp_cell(m.get("grasp")), latency_cell(latency.get(est))])
    headers = ["estimator"] + [h for _, h in POSE_HEADERS] + ["grasp success [95% CI]", "latency s (mean/med)"]
    return format_table(headers, rows, markdown)


INTERVAL_HEADERS = [("3D25", "3D25"), ("3D50", "3D50"), ("10deg5cm", "10°5cm"), ("10deg10cm", "10°10cm"),
                    ("recall_10deg5cm", "R10°5cm")]
"""(metrics.json column, printed header) of the cells that carry a `ci95` interval."""


def interval_cell(value, ci: dict | None) -> str:
    """'38.6 [30.1, 47.0]' (percent), the bare value without an interval, '-' without a value."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return f"{value:.1f}" if not ci else f"{value:.1f} [{ci['low']:.1f}, {ci['high']:.1f}]"


def interval_table(metrics: dict, split: str, markdown: bool = False) -> str:
    """One row per estimator of `split`: the Table I cells with their 95 % intervals."""
    rows = [[est] + [interval_cell(m.get(key), m.get("ci95", {}).get(key)) for key, _ in INTERVAL_HEADERS]
            for est, m in metrics["splits"].get(split, {}).items()]
    return format_table(["estimator"] + [h for _, h in INTERVAL_HEADERS], rows, markdown)


def paired_table(paired: dict, markdown: bool = False) -> str:
    """Grasp success of each estimator against the reference on identical trials."""
    ref = paired["reference"]
    headers = ["estimator", "trials", f"{ref} %", "estimator %", "diff pp [95% CI]", "± pp", "only ref", "only est",
               "McNemar p", "bootstrap p"]
    rows = []
    for est, r in paired["estimators"].items():
        if not r["n"]:
            rows.append([est, "0"] + ["-"] * 8)
            continue
        rows.append([est, str(r["n"]), f"{100 * r['rate_reference']:.1f}", f"{100 * r['rate_estimator']:.1f}",
                     f"{100 * r['diff']:+.1f} [{100 * r['ci_low']:+.1f}, {100 * r['ci_high']:+.1f}]",
                     f"{100 * (r['ci_high'] - r['ci_low']) / 2:.1f}",
                     str(r["only_reference"]), str(r["only_estimator"]), f"{r['p_mcnemar']:.3g}",
                     f"<{1 / r['n_boot']:.0e}" if r["p_bootstrap"] <= 1 / r["n_boot"] else f"{r['p_bootstrap']:.3g}"])
    return format_table(headers, rows, markdown)


def report(metrics: dict, markdown: bool = False) -> str:
    """All split tables (and the paired comparison, if any) as one document, labelled with the
    scoring protocol (`metrics["protocol"]`; `all` when absent)."""
    protocol = metrics.get("protocol", "all")
    parts = [f"Scoring protocol: `{protocol}`" if markdown else f"Scoring protocol: {protocol}", ""]
    for split, title in SPLIT_TITLES.items():
        if split in metrics["splits"]:
            head = f"## {title} (`{split}`)" if markdown else f"{title} ({split})"
            parts += [head, "", split_table(metrics, split, markdown), ""]
            if any("ci95" in m for m in metrics["splits"][split].values()):
                sub = "95 % intervals, test instances and scenes resampled"
                parts += [f"### {sub[0].upper()}{sub[1:]}" if markdown else f"{sub[0].upper()}{sub[1:]}", "",
                          interval_table(metrics, split, markdown), ""]
    paired = metrics.get("paired")
    if paired and paired.get("estimators"):
        head = f"grasp success vs {paired['reference']}, paired over identical (scene, object) trials"
        parts += [f"## {head[0].upper()}{head[1:]}" if markdown else head[0].upper() + head[1:], "",
                  paired_table(paired, markdown), ""]
    note = (f"AP columns in percent (VOC all-point, tied scores as one block; {PROTOCOL_NOTES[protocol]}). "
            "3D = NOCS-protocol IoU (per-axis), oIoU = exact oriented-box IoU; symmetric objects take the max "
            "over 20 rotations about y. rot° / trans cm: mean errors over records with both a ground truth and "
            "a prediction (the same under both protocols). R10°5cm: percent of ground truths whose own prediction "
            "is within 10°/5 cm (per category, then averaged), the 10°5cm AP a perfect ranking would reach. "
            "Grasp: success rate with its Wilson 95 % interval; paired: the difference, its paired-bootstrap "
            "95 % interval and half-width (± pp). Table I intervals resample test instances (within category) "
            "and scenes, not only objects (eval.pose_intervals, protocol `all`).")
    parts.append(("_" + note + "_") if markdown else note)
    return "\n".join(parts) + "\n"
