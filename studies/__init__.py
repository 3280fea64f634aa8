"""Measurement, diagnosis and validation commands, kept apart from the library packages.

Each module with a `__main__` block is a command (`python -m studies.<path>`); they build on the
library (envs, perception, grasping, eval) and are never imported by it.

- `studies.scene_cache`: rendered env scenes cached on disk, the harness every diagnosis shares
- `studies.report`: the per-category loop, report writing and number format of the diagnoses
- `studies.stereopose`: StereoPose's NOCS diagnosis and its validation of solver choices
- `studies.baselines`: the rivals' diagnoses and validations (SPD/SGPA points, KeyPose, DFNet)
- `studies.render`: renderer speed, image quality against a reference, the depth sensor on glass
- `studies.speed`: network, solver, scoring and grasping speed; the benchmark's backends
  (`backends_speed`) and a fresh machine's first run (`cold_start`)
- `studies.instance_intervals`: would more test instances narrow Table I's intervals
- `studies.depth_table`: the depth-completion table (raw vs completed depth error)
- `studies.sample_records`: synthetic records for trying the scorer
- `studies.catalogue`: the procedural instances' size ranges, mass and generation time
"""
