"""One training package for every network (StereoPose and the baselines).

- `config`: the base train config (`TrainConfig`), the base of every model's config (`RunConfig`:
  name + train), strict JSON round trip, 'section.field=value' overrides, presets.
- `checkpoint`: checkpoint directories (model.pt, config.json, train.json) and the resume state.
- `loop`: the one training loop (`run_training(TrainRun, ModelTraining)`): resumable, with an
  optional wall-clock limit.
- `cli`: the shared command line (`train_command`) every training command is built from.
- `shard_writer`: the resumable, parallel writer of numbered `.npz` shards plus manifest.
- `log`: the loss log (JSON lines) and its curve.

A model's own modules keep only what is model-specific: network, loss, data adapter, presets.
"""
