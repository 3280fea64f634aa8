"""The benchmark runner behind `python -m eval.benchmark`: its options (`config`), one scene's
records for every estimator (`scene`), the resumable records store (`store`), and the worker
layouts (`workers`)."""
