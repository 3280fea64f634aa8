"""One training package for every network (StereoPose and the baselines).

- `config`: the base of every model's config (`RunConfig`: name + train + the model's sections),
  the shared schedule (`TrainConfig`) and image-data fields (`ImageDataConfig`), strict JSON
  round trip, 'section.field=value' overrides, presets.
- `checkpoint`: checkpoint directories (model.pt, config.json, train.json) and the resume state.
- `loop`: the one training loop (`run_training(TrainRun, build)`): resumable (a kill -9 loses at
  most one checkpoint interval), with an optional wall-clock limit.
- `cli`: the command line every training command is built from (`TrainCommand`).
- `batches`: collation, loaders, epoch iteration, validation means, stream-based model parts.
- `device`: device names and CPU threads.
- `log`: the loss log (JSON lines) and its curve.
- `shard_writer`, `shard_format`, `scenes`: the one resumable shard writer, the checks every shard
  reader shares, and the scene settings every shard generator shares.

A model's own modules keep only what is model-specific: network, loss, data adapter, presets.
"""
