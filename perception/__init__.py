"""Pose estimators: the estimator API and registry, StereoPose, baselines and the oracle."""
from perception.api import CheckpointError, EstimatorLike, Observation, PoseEstimate, PoseEstimator
from perception.registry import list_estimators, make_estimator

__all__ = ["CheckpointError", "EstimatorLike", "Observation", "PoseEstimate", "PoseEstimator", "make_estimator", "list_estimators"]
