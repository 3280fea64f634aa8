"""Evaluation tools for the RGB-D baselines: the NOCS diagnosis of the point-cloud rivals SPD and
SGPA (`python -m studies.baselines.diagnose_points`), on StereoPose's cached diagnosis scenes."""
