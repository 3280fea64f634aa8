"""The results record format (docs/design.md §records): JSON Lines, one record per ground-truth object and
estimator, plus one per spurious prediction (`gt` null). Running writes records, scoring reads
them; nothing in between.

    {"scene": "test-0007", "estimator": "stereopose", "category": "mug", "object": 2,
     "gt":   {"R": [[...], [...], [...]], "t": [x, y, z], "extents": [dx, dy, dz], "handle_visible": true},
     "pred": {"R": [[...], [...], [...]], "t": [x, y, z], "extents": [dx, dy, dz], "score": 0.93,
              "category": "mug"},
     "grasp": {"success": true, ...}, "latency_s": 0.41}

Required fields and their rules (`validate_record`):
- `scene`: string or integer; `estimator`: non-empty string; `category`: bottle, cup or mug;
- `object`: string or integer (may be null only when `gt` is null);
- `gt`: null or {R, t, extents, handle_visible}; `pred`: null (a miss) or {R, t, extents, score};
  never both null. R is 3×3, t and extents 3-vectors (metres), all finite; R is a rotation
  (‖RRᵀ − I‖∞ ≤ 1e-3, det > 0, the tolerance of `PoseEstimate.problems`); extents are positive;
  `handle_visible` is a boolean; `score` is finite. A prediction with non-finite numbers is an
  error: the benchmark turns such outputs into misses before writing. `pred.category` (optional:
  records written before it was stored lack it) is the category the estimator predicted; one
  that differs from `category` scores as a miss plus a false positive (`eval.score.split_mislabelled`).
- `grasp`: null or an object with a boolean `success` (other keys free);
- `latency_s`: a finite number ≥ 0, or null when not measured.
Other top-level keys (`error`, `extras`, ...) are kept as they are.

`read_records` validates every line; the first malformed one raises `RecordError` naming the
file, the line number and the field. Nothing is skipped: blank lines, a truncated last line and a
second record for the same (scene, estimator, object) ground truth are errors too.
"""
from __future__ import annotations

import gzip
import json
import math
import os
import zlib
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from assets.categories import CATEGORIES
from common.atomic import naming

REQUIRED_FIELDS = ("scene", "estimator", "category", "object", "gt", "pred", "grasp", "latency_s")
ROTATION_TOLERANCE = 1e-3


class RecordError(ValueError):
    """A malformed record: `path`, `line` (1-based) and `field` say where, `reason` says what."""

    def __init__(self, reason: str, field: str | None = None, path: str | os.PathLike | None = None,
                 line: int | None = None):
        self.reason, self.field, self.path, self.line = reason, field, path, line
        where = []
        if path is not None:
            where.append(str(path))
        if line is not None:
            where.append(f"line {line}")
        if field is not None:
            where.append(f"field '{field}'")
        super().__init__(f"{', '.join(where)}: {reason}" if where else reason)

    def at(self, path, line) -> "RecordError":
        return RecordError(self.reason, self.field, path, line)


_FAST_TYPES = {int, float}


def _number(x, field: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise RecordError(f"expected a number, got {type(x).__name__} {x!r:.40}", field)
    x = float(x)
    if not math.isfinite(x):
        raise RecordError(f"expected a finite number, got {x}", field)
    return x


def _numbers(values, field: str, index) -> list[float]:
    """Floats of `values`; on a bad entry the error names `field` + index(i) of that entry."""
    if set(map(type, values)) <= _FAST_TYPES:
        out = list(map(float, values))
        if math.isfinite(sum(out)):  # a NaN or an infinity makes the sum non-finite
            return out
    return [_number(v, field + index(i)) for i, v in enumerate(values)]  # names the bad entry


def _vec3(x, field: str) -> list[float]:
    if type(x) is not list or len(x) != 3:
        raise RecordError(f"expected a list of 3 numbers, got {x!r:.60}", field)
    return _numbers(x, field, lambda i: f"[{i}]")


def _rotation(x, field: str) -> list[list[float]]:
    if type(x) is not list or len(x) != 3 or not all(type(r) is list and len(r) == 3 for r in x):
        raise RecordError(f"expected a 3x3 nested list of numbers, got {x!r:.60}", field)
    a, b, c, d, e, f, g, h, i = _numbers(x[0] + x[1] + x[2], field, lambda k: f"[{k // 3}][{k % 3}]")
    err = max(abs(a * a + b * b + c * c - 1), abs(d * d + e * e + f * f - 1), abs(g * g + h * h + i * i - 1),
              abs(a * d + b * e + c * f), abs(a * g + b * h + c * i), abs(d * g + e * h + f * i))
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if err > ROTATION_TOLERANCE or det <= 0:
        raise RecordError(f"not a rotation matrix (|RR^T - I| = {err:.2g}, det = {det:.3g})", field)
    return [[a, b, c], [d, e, f], [g, h, i]]


def _pose(x, field: str, extra: str) -> dict:
    if not isinstance(x, dict):
        raise RecordError(f"expected an object or null, got {type(x).__name__}", field)
    for key in ("R", "t", "extents", extra):
        if key not in x:
            raise RecordError("missing", f"{field}.{key}")
    out = dict(x)
    out["R"] = _rotation(x["R"], f"{field}.R")
    out["t"] = _vec3(x["t"], f"{field}.t")
    out["extents"] = _vec3(x["extents"], f"{field}.extents")
    if min(out["extents"]) <= 0:
        raise RecordError(f"extents must be positive, got {out['extents']}", f"{field}.extents")
    return out


def validate_record(rec: Any) -> dict:
    """Check one record (a parsed JSON object) and return a normalised copy (numbers as floats).

    Raises `RecordError` with the offending field; `read_records` adds the file and line."""
    if not isinstance(rec, dict):
        raise RecordError(f"a record must be a JSON object, got {type(rec).__name__}", "(record)")
    for key in REQUIRED_FIELDS:
        if key not in rec:
            raise RecordError("missing", key)
    out = dict(rec)
    for key in ("scene", "object"):
        v = rec[key]
        if key == "object" and v is None and rec["gt"] is None:
            continue
        if not isinstance(v, (str, int)) or isinstance(v, bool):
            raise RecordError(f"expected a string or an integer, got {v!r:.40}", key)
    if not isinstance(rec["estimator"], str) or not rec["estimator"]:
        raise RecordError(f"expected a non-empty string, got {rec['estimator']!r:.40}", "estimator")
    if rec["category"] not in CATEGORIES:
        raise RecordError(f"expected one of {', '.join(CATEGORIES)}, got {rec['category']!r:.40}", "category")
    if rec["gt"] is None and rec["pred"] is None:
        raise RecordError("gt and pred are both null: a record needs a ground truth or a prediction", "pred")
    if rec["gt"] is not None:
        out["gt"] = gt = _pose(rec["gt"], "gt", "handle_visible")
        if not isinstance(gt["handle_visible"], bool):
            raise RecordError(f"expected true or false, got {gt['handle_visible']!r:.40}", "gt.handle_visible")
    if rec["pred"] is not None:
        out["pred"] = pred = _pose(rec["pred"], "pred", "score")
        pred["score"] = _number(pred["score"], "pred.score")
        if "category" in pred and pred["category"] not in CATEGORIES:
            raise RecordError(f"expected one of {', '.join(CATEGORIES)}, got {pred['category']!r:.40}", "pred.category")
    grasp = rec["grasp"]
    if grasp is not None:
        if not isinstance(grasp, dict):
            raise RecordError(f"expected an object or null, got {type(grasp).__name__}", "grasp")
        if not isinstance(grasp.get("success"), bool):
            raise RecordError(f"expected true or false, got {grasp.get('success', 'nothing')!r:.40}", "grasp.success")
    if rec["latency_s"] is not None:
        out["latency_s"] = lat = _number(rec["latency_s"], "latency_s")
        if lat < 0:
            raise RecordError(f"must be >= 0, got {lat}", "latency_s")
    return out


def iter_records(path: str | os.PathLike, check_duplicates: bool = True) -> Iterator[dict]:
    """Validated records of a JSON Lines file (gzip-compressed when its name ends in .gz, as
    committed results are), in file order; raises `RecordError` at the first malformed line
    (file, line number, field)."""
    seen: dict[tuple, int] = {}
    with (gzip.open if str(path).endswith(".gz") else open)(path, "rb") as f:
        for lineno, line in enumerate(_lines(f, path), 1):
            if not line.endswith(b"\n"):
                raise RecordError("the last line is incomplete (no newline): a crashed writer? "
                                  "see records.drop_incomplete_tail", "(line)", path, lineno)
            if not line.strip():
                raise RecordError("blank line", "(line)", path, lineno)
            try:
                raw = json.loads(line)
            except json.JSONDecodeError as e:
                raise RecordError(f"not valid JSON: {e.msg} at column {e.colno}", "(line)", path, lineno) from None
            except UnicodeDecodeError as e:
                raise RecordError(f"not UTF-8 text: {e.reason} at byte {e.start}", "(line)", path, lineno) from None
            try:
                rec = validate_record(raw)
            except RecordError as e:
                raise e.at(path, lineno) from None
            if check_duplicates and rec["gt"] is not None:
                key = (rec["scene"], rec["estimator"], rec["object"])
                if key in seen:
                    raise RecordError(f"a second record for scene {key[0]!r}, estimator {key[1]!r}, object "
                                      f"{key[2]!r} (first on line {seen[key]})", "object", path, lineno)
                seen[key] = lineno
            yield rec


def _lines(f, path) -> Iterator[bytes]:
    """The lines of an open (gzip) file; RecordError naming `path` when its gzip stream is cut
    short or is no gzip stream at all (a plain file named .gz)."""
    lineno = 0
    try:
        for lineno, line in enumerate(f, 1):
            yield line
    except (EOFError, gzip.BadGzipFile, zlib.error) as err:
        raise RecordError(f"not a complete gzip file: it breaks off after {lineno} lines ({type(err).__name__}: "
                          f"{err}); fetch or compress it again", None, path) from None


def read_records(path: str | os.PathLike, check_duplicates: bool = True) -> list[dict]:
    """All validated records of a JSON Lines file (see `iter_records`)."""
    return list(iter_records(path, check_duplicates))


def jsonable(x: Any) -> Any:
    """`x` with numpy arrays and scalars turned into lists and Python numbers, recursively."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.generic):
        return x.item()
    return x


def make_record(scene, estimator: str, category: str, object, gt: dict | None = None,
                pred: dict | None = None, grasp: dict | None = None, latency_s: float | None = None,
                **extra) -> dict:
    """A validated record from Python/numpy values: `gt` = {R, t, extents, handle_visible},
    `pred` = {R, t, extents, score} (numpy arrays welcome); `extra` keys are added as they are."""
    rec = {"scene": scene, "estimator": estimator, "category": category, "object": object,
           "gt": gt, "pred": pred, "grasp": grasp, "latency_s": latency_s, **extra}
    return validate_record(jsonable(rec))


def drop_incomplete_tail(path: str | os.PathLike) -> bool:
    """Remove a last line that lacks its newline (left by a writer that died mid-line).

    Returns whether anything was removed. Call it explicitly before appending to such a file."""
    with open(path, "rb+") as f:
        data = f.read()
        if not data or data.endswith(b"\n"):
            return False
        f.truncate(data.rfind(b"\n") + 1)
        return True


class RecordWriter:
    """Appends validated records to a JSON Lines file, one flushed line each.

        with RecordWriter("out/records.jsonl") as w:
            w.write(make_record(...))      # or a plain dict in the record format

    `append=False` starts the file afresh. Appending to a file whose last line is incomplete
    raises `RecordError` (see `drop_incomplete_tail`). One writer per file at a time: parallel
    workers should send records to a single writer (or write files of their own)."""

    def __init__(self, path: str | os.PathLike, append: bool = True):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if append and self.path.exists() and self.path.stat().st_size:
            with open(self.path, "rb") as f:
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":
                    raise RecordError("ends with an incomplete line; call records.drop_incomplete_tail first",
                                      None, self.path)
        self._f = open(self.path, "a" if append else "w", encoding="utf-8")
        self.count = 0

    def write(self, record: dict) -> dict:
        """Validate `record` (numpy values allowed), append it as one line and flush; returns it.
        An OSError (a full disk, say) names the file."""
        rec = validate_record(jsonable(record))
        try:
            self._f.write(json.dumps(rec, allow_nan=False, separators=(",", ":")) + "\n")
            self._f.flush()
        except OSError as err:
            raise naming(err, self.path) from None
        self.count += 1
        return rec

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> "RecordWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
