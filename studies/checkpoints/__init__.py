"""Checkpoints measured on validation scenes of train instances: which one ships, and the learning curve.

- `validation`: one checkpoint of any estimator on the validation scenes (cached rows, AP table,
  paired differences);
- `choose`: a candidate against the shipped checkpoint; it replaces it only when the validation
  10deg5cm AP says it is better (`python -m studies.checkpoints.choose`);
- `learning_curve`: validation AP against training samples seen, fitted and plotted
  (`python -m studies.checkpoints.learning_curve`).
"""
