"""Pose estimators: the estimator API and registry, StereoPose, baselines and the oracle."""
