"""Metrics, the results record format, scoring, the benchmark command and its reports.

Modules (each usable on its own; nothing is re-exported here):

- `eval.records`: JSON Lines records (`RecordWriter`, `make_record`, `read_records`, `RecordError`)
- `eval.score`: `score_records(records) -> dict` (metrics.json) and `python -m eval.score RECORDS.jsonl`
- `eval.pose_errors`: per-record and per-pair errors (`evaluate`, `ErrorTable`) that scoring starts from
- `eval.rotation`: rotation / translation errors with the symmetry rules
- `eval.iou`: `iou_3d` (NOCS protocol, per axis) and `iou_oriented` (exact oriented-box IoU)
- `eval.ap`: VOC all-point AP, thresholds and curves
- `eval.nocs_protocol`: the NOCS evaluation code's matching rule (`eval.score --protocol nocs`)
- `eval.stats`: Wilson interval, McNemar exact test, paired bootstrap
- `eval.pose_intervals`: Table I intervals that resample test instances and scenes (`ci95` in metrics.json)
- `eval.compare`: `python -m eval.compare A B`, how many outcomes of two records files differ and by how much
- `eval.depth_metrics`: RMSE, MAE, REL, δ<1.05/1.10/1.25 on object pixels (the paper's Table II)
- `eval.plots`, `eval.tables`: NOCS-style AP curves (PNG) and text / markdown tables
- `studies.sample_records` (synthetic records for trying the scorer), `studies.speed.score_speed` (scoring speed)
"""
