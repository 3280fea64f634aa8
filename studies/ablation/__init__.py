"""The paper's ablation (its Table III): StereoPose variants trained alike, scored on the same mugs.

A = back-view NOCS (`model.back_view`), B = parallax attention fusion (`model.parallax_attention`),
C = the epipolar loss (`loss.epipolar`). Rows 1-8 take every combination, row 8 the full model.

    python -m studies.ablation --data DIR --out results/ablation [--steps N --batch-size B] [--table-only]

- `variants`: the rows, their training overrides, and the benchmark estimators that load them;
- `training`: train what is missing, two runs at a time, resumable, outputs copied to --out,
  each run on the budget's categories (`data.categories`, default mug);
- `evaluation`: each variant evaluated alone as soon as it has trained, its records, metrics and
  evaluation key kept under OUT/<variant>/ (a kept variant is never trained or evaluated again);
- `cached_scenes`: the benchmark's pose evaluation on scene renders cached on disk (rendered once
  for every variant);
- `table`: APs with paired bootstrap intervals (objects resampled), differences against row 8,
  markdown, JSON and a plot, of the variants done so far (marked partial while some are missing).

See docs/training.md §Ablation.
"""
