"""Errors of records, computed once for scoring (`eval.score`): per record and, for the NOCS
protocol, per same-scene (ground truth, prediction) pair.

Rotation and translation errors follow `eval.rotation`, IoUs `eval.iou` (symmetry from the
ground truth's category and `handle_visible`). Arrays are in record order; NaN where a record
lacks a ground truth or a prediction.
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from eval.iou import iou_3d, iou_oriented
from eval.nocs_protocol import PairTable, group_pairs
from eval.rotation import is_symmetric, rotation_error_deg, translation_error_cm


@dataclass
class ErrorTable:
    """Per-record arrays (record order) with every error computed once."""

    estimator: np.ndarray
    category: np.ndarray
    trial: list
    """(scene, object) of each record; the pairing key of grasp comparisons."""
    has_gt: np.ndarray
    has_pred: np.ndarray
    score: np.ndarray
    rot_err: np.ndarray
    """degrees; NaN unless the record has a ground truth and a prediction (also below)."""
    trans_err: np.ndarray
    """cm"""
    iou3d: np.ndarray
    oiou: np.ndarray
    grasp: np.ndarray
    """1 success, 0 failure, −1 no grasp recorded."""
    latency: np.ndarray
    """seconds; NaN when not measured."""
    pairs: PairTable | None = None
    """every same-scene (ground truth, prediction) pair of an estimator and category: the NOCS
    protocol's candidates (None unless `evaluate(..., pairs=True)`, as is `key`)."""
    key: np.ndarray | None = None
    """ints: the rank of each record's content (scene, object, poses), an order-free tiebreak."""


def _stack(records, key, field, shape):
    out = np.zeros((len(records),) + shape)
    idx = [i for i, r in enumerate(records) if r[key] is not None]
    if idx:
        out[idx] = np.array([records[i][key][field] for i in idx], float)
    return out


def evaluate(records: list[dict], workers: int = 1, pairs: bool = False) -> ErrorTable:
    """Errors of validated records (see `eval.records`); `workers` > 1 computes oIoU in that
    many processes; `pairs` also computes the errors of every same-scene pair (`PairTable`)."""
    n = len(records)
    has_gt = np.array([r["gt"] is not None for r in records], bool)
    has_pred = np.array([r["pred"] is not None for r in records], bool)
    category = np.array([r["category"] for r in records], dtype=str)
    Rg, tg, eg = (_stack(records, "gt", f, s) for f, s in (("R", (3, 3)), ("t", (3,)), ("extents", (3,))))
    Rp, tp, ep = (_stack(records, "pred", f, s) for f, s in (("R", (3, 3)), ("t", (3,)), ("extents", (3,))))
    handle = np.array([bool(r["gt"]["handle_visible"]) if r["gt"] is not None else False for r in records], bool)
    both = np.flatnonzero(has_gt & has_pred)
    estimator = np.array([r["estimator"] for r in records], dtype=str)
    if pairs:
        group = np.array([f"{e}\0{c}\0{r['scene']}" for e, c, r in zip(estimator, category, records)], dtype=str)
        g, p = group_pairs(group, has_gt, has_pred)  # includes every record's own pair (g == p)
    else:
        g = p = both
    sym = is_symmetric(category[g], handle[g]) if len(g) else np.zeros(0, bool)
    errors = _pair_errors(Rg[g], tg[g], eg[g], Rp[p], tp[p], ep[p], sym, workers)
    own = g == p
    full = lambda key: _scatter(n, g[own], errors[key][own])
    pair_table = PairTable(gt=g, pred=p, **errors) if pairs else None
    return ErrorTable(
        estimator=estimator,
        category=category,
        trial=[(r["scene"], r["object"]) for r in records],
        has_gt=has_gt, has_pred=has_pred,
        score=np.array([r["pred"]["score"] if r["pred"] is not None else np.nan for r in records], float),
        rot_err=full("rot_err"),
        trans_err=full("trans_err"),
        iou3d=full("iou3d"),
        oiou=full("oiou"),
        grasp=np.array([-1 if r["grasp"] is None else int(r["grasp"]["success"]) for r in records], np.int8),
        latency=np.array([np.nan if r["latency_s"] is None else r["latency_s"] for r in records], float),
        pairs=pair_table,
        key=_content_rank(records) if pairs else None,
    )


def _pair_errors(Rg, tg, eg, Rp, tp, ep, symmetric, workers: int) -> dict[str, np.ndarray]:
    """iou3d, oiou, rot_err (degrees), trans_err (cm) of (ground truth, prediction) pose pairs,
    (P,) each. oIoU is 0 without computing it where the boxes' bounding spheres are apart (no
    rotation about a box's own centre can make them meet): most cross-object pairs."""
    apart = np.linalg.norm(tg - tp, axis=1) > (np.linalg.norm(eg, axis=1) + np.linalg.norm(ep, axis=1)) / 2
    near = np.flatnonzero(~apart)
    oiou = np.zeros(len(tg))
    if len(near):
        oiou[near] = iou_oriented(Rg[near], tg[near], eg[near], Rp[near], tp[near], ep[near],
                                  symmetric=symmetric[near], workers=workers)
    return {"iou3d": iou_3d(Rg, tg, eg, Rp, tp, ep, symmetric=symmetric), "oiou": oiou,
            "rot_err": rotation_error_deg(Rg, Rp, symmetric), "trans_err": translation_error_cm(tg, tp)}


def _content_rank(records: list[dict]) -> np.ndarray:
    """(N,) ints: each record's rank among the records sorted by their content, so that a tie
    broken by it does not depend on the records' order (identical records tie harmlessly)."""
    keys = [json.dumps([str(r["scene"]), str(r["object"]), r["estimator"], r["gt"], r["pred"]], sort_keys=True)
            for r in records]
    rank = np.empty(len(keys), int)
    rank[np.argsort(np.array(keys, dtype=str), kind="stable")] = np.arange(len(keys))
    return rank


def _scatter(n, idx, values):
    out = np.full(n, np.nan)
    out[idx] = values
    return out
