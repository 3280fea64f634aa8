"""Scoring speed: `python -m studies.speed.score_speed --records 100000 [--workers 2] [--json OUT.json]`.

Synthesises about that many records (studies.sample_records, seeded), writes them to a temporary
JSON Lines file, and times `python -m eval.score`'s work on it: reading and validating the
file, then scoring (errors, both IoU kinds with the symmetric max, AP at every column and
curve threshold). Prints the seconds (wall and CPU, with the 1-minute load average: on a shared
machine wall time depends on the neighbours) and writes them as JSON. Goal: 100 000
records in ≤ 30 s on 2 cores.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from eval.records import read_records
from studies.sample_records import synthesise
from eval.score import default_workers, score


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.speed.score_speed", description=__doc__.split("\n\n")[0])
    p.add_argument("--records", type=int, default=100_000, help="about how many records to synthesise")
    p.add_argument("--workers", type=int, default=None, help="processes for oIoU (default: the CPUs available)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", default="out/speed_score.json", help="where to write the figures")
    args = p.parse_args(argv)
    workers = args.workers or default_workers()

    # 3 synthetic estimators, 3 objects per scene on average, a few spurious predictions
    n_scenes = max(1, round(args.records / 9.4))
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "records.jsonl"
        t0 = time.perf_counter()
        with open(path, "w") as f:
            from eval.records import jsonable
            for rec in synthesise(n_scenes, args.seed):
                f.write(json.dumps(jsonable(rec)) + "\n")
        t_make = time.perf_counter() - t0

        c0, t0 = time.process_time(), time.perf_counter()
        records = read_records(path)
        t_read = time.perf_counter() - t0
        t1 = time.perf_counter()
        scores = score(records, workers=workers)
        t_score = time.perf_counter() - t1
        cpu_main = time.process_time() - c0
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu_workers = children.ru_utime + children.ru_stime  # the oIoU worker processes, once reaped
    table = scores.table
    both = table.has_gt & table.has_pred
    result = {
        "records": len(records), "records_with_gt_and_pred": int(both.sum()),
        "workers": workers, "cpus_available": default_workers(),
        "seconds_read_validate": round(t_read, 3), "seconds_score": round(t_score, 3),
        "seconds_total": round(t_read + t_score, 3), "cpu_seconds_main_process": round(cpu_main, 3),
        "cpu_seconds_worker_processes": round(cpu_workers, 3),
        "seconds_synthesise_not_timed": round(t_make, 3),
        "goal_seconds": 30.0, "python": platform.python_version(), "numpy": np.__version__,
        "machine": platform.machine(), "load_average_1min": round(os.getloadavg()[0], 2),
    }
    print(f"{result['records']} records ({result['records_with_gt_and_pred']} with gt and pred), "
          f"{workers} worker(s): read+validate {t_read:.2f} s, score {t_score:.2f} s, "
          f"total {t_read + t_score:.2f} s (goal <= 30 s); CPU {cpu_main:.1f} s main + {cpu_workers:.1f} s "
          f"workers; load average {result['load_average_1min']}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
