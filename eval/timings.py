"""Per-estimator latency from the records: total, network and solver ms per object, and misses.

`latency_s` is in every record; `network_s` / `solver_s` only where the estimator reports them
(StereoPose: its batched network pass shared over the objects, and each object's own solve).
"""
from __future__ import annotations

import math

TIMING_KEYS = ("latency_s", "network_s", "solver_s")


def timing_summary(records: list[dict]) -> dict[str, dict]:
    """{estimator: {objects, misses, miss_reasons, latency/network/solver_ms_per_object}} over the
    ground-truth records (spurious predictions left out)."""
    out: dict[str, dict] = {}
    for name in sorted({r["estimator"] for r in records}):
        rows = [r for r in records if r["estimator"] == name and r["gt"] is not None]
        entry: dict = {"objects": len(rows), "misses": sum(r["pred"] is None for r in rows)}
        for key in TIMING_KEYS:
            values = [float(r[key]) for r in rows if r.get(key) is not None]
            if values:
                entry[key.replace("_s", "_ms_per_object")] = 1000 * math.fsum(values) / len(values)
        reasons: dict[str, int] = {}
        for r in rows:
            if r["pred"] is None:
                reason = str(r.get("error", "no estimate")).split(":")[0]
                reasons[reason] = reasons.get(reason, 0) + 1
        entry["miss_reasons"] = dict(sorted(reasons.items(), key=lambda kv: -kv[1]))
        out[name] = entry
    return out


def _ms(value: float | None) -> str:
    return "-" if value is None else f"{value:.1f}"


def timing_table(summary: dict[str, dict]) -> str:
    """The summary as a markdown table: one row per estimator."""
    lines = ["| estimator | objects | misses | ms/object | network ms | solver ms |", "|---|---:|---:|---:|---:|---:|"]
    for name, t in summary.items():
        lines.append(f"| {name} | {t['objects']} | {t['misses']} | {_ms(t.get('latency_ms_per_object'))} | "
                     f"{_ms(t.get('network_ms_per_object'))} | {_ms(t.get('solver_ms_per_object'))} |")
    return "\n".join(lines)
