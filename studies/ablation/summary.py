"""The ablation's short tables for the README and docs/results.md, from `ablation.json`.

    python -m studies.ablation.summary [results/ablation/ablation.json]

Prints two markdown tables: the README's (rows as columns: 3D50 and 10°5cm, ours beside the
paper's, and the median rotation error) and docs/results.md's (one line per variant: every cell
with its 95 % interval and the paper's value, the paired 10°5cm differences against row 8 and,
for rows 2-4, row 1). Rows not evaluated yet show "–".
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from studies.ablation.table import PAPER, ROTATION, _diff
from studies.ablation.variants import ROWS, Variant

IDEAS = "ABC"


def _ideas(row: int) -> str:
    return "".join(letter for letter, on in zip(IDEAS, ROWS[row]) if on) or "none"


def _paper(result: dict) -> dict[str, list[float]]:
    """The paper's Table III as ablation.json keeps it (row as a string -> COLUMNS)."""
    return result.get("paper") or {str(r): list(v) for r, v in PAPER.items()}


def readme_table(result: dict, seed: int = 0) -> str:
    """The eight rows of `seed` as columns; '–' where a row is missing."""
    rows = result["rows"]
    cells = {r: rows.get(Variant(r, seed).name) for r in sorted(ROWS)}
    fmt = lambda r, col, key="ap": "–" if cells[r] is None else f"{cells[r][col][key]:.1f}"  # noqa: E731
    paper = _paper(result)
    lines = ["| row (ideas) | " + " | ".join(f"{r} ({_ideas(r)})" for r in sorted(ROWS)) + " |",
             "|---|" + "---:|" * len(ROWS)]
    for label, col, c in (("3D50", "3D50", 1), ("10°5cm", "10deg5cm", 2)):
        lines.append(f"| {label} ours | " + " | ".join(fmt(r, col) for r in sorted(ROWS)) + " |")
        lines.append(f"| {label} paper | " + " | ".join(f"{paper[str(r)][c]:.1f}" for r in sorted(ROWS)) + " |")
    lines.append("| median rot. error ours, ° | " + " | ".join(fmt(r, ROTATION, "median") for r in sorted(ROWS)) + " |")
    return "\n".join(lines) + "\n"


def results_table(result: dict) -> str:
    """One line per variant (first seed's rows 1-8, then the other seeds' rows)."""
    rows = result["rows"]
    paper = _paper(result)
    seeds = sorted({Variant.parse(name).seed for name in rows} | {0})
    lines = ["| row | A | B | C | 3D25 | 3D50 | 10°5cm | median rot. error, ° | 10°5cm − row 8 | 10°5cm − row 1 |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---:|"]
    for seed in seeds:
        for r in sorted(ROWS):
            name = Variant(r, seed).name
            if seed != seeds[0] and name not in rows:
                continue
            marks = " | ".join("✓" if on else "–" for on in ROWS[r])
            label = f"{r}" if seed == seeds[0] else f"{r}, seed {seed}"
            x = rows.get(name)
            aps = [f"{x[col]['ap']:.1f} [{x[col]['lo']:.1f}, {x[col]['hi']:.1f}] ({paper[str(r)][c]:.1f})" if x
                   else f"– ({paper[str(r)][c]:.1f})" for c, col in enumerate(("3D25", "3D50", "10deg5cm"))]
            rot = f"{x[ROTATION]['median']:.1f} [{x[ROTATION]['lo']:.1f}, {x[ROTATION]['hi']:.1f}]" if x else "–"
            d8 = _diff(x["10deg5cm"]) if x else "–"
            d1 = _diff(x["10deg5cm"], "diff1") if x else "–"
            lines.append(f"| {label} | {marks} | " + " | ".join([*aps, rot, d8, d1]) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m studies.ablation.summary", description=__doc__.splitlines()[0])
    parser.add_argument("table", nargs="?", type=Path, default=Path("results/ablation/ablation.json"))
    args = parser.parse_args(argv)
    result = json.loads(args.table.read_text())
    print("README:\n\n" + readme_table(result) + "\ndocs/results.md:\n\n" + results_table(result), end="")


if __name__ == "__main__":
    main()
