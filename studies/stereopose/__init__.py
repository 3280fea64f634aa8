"""StereoPose-specific evaluation tools: the NOCS diagnosis (`python -m studies.stereopose.diagnose`)
and the validation of the solver's thresholds and pose score (`python -m studies.stereopose.validate`),
on renders cached per render setting (`scene_cache`)."""
