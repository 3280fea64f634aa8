"""The paper's rivals as real estimators (issue 8), trained on the same simulated data.

Depth completion in the manner of TransCG's DFNet (`depth_data`, `dfnet`, `train_dfnet`,
`studies.depth_table` for Table II), an SPD-style RGB-D category-level estimator on completed / raw / ground-truth
depth (`spd_model`, `train_spd`, `spd_estimator` (with `perception.similarity`): `spd_completed`, `spd_raw`,
`spd_gtdepth`), and a KeyPose-style stereo keypoint estimator (`keypoints`, `keypose_model`,
`train_keypose`, `keypose_estimator`: `keypose`). Checkpoints live in `assets/checkpoints/<name>/`
(`dfnet`, `spd`, `keypose`); making them (CPU presets; `--threads 1` is fastest on a busy machine):

    python -m perception.baselines.dfnet.datagen --split train --scenes 1200 --out data/depth_train --workers 2
    python -m perception.baselines.dfnet.datagen --split test --scenes 200 --out data/depth_test --workers 2 --seed 1
    python -m perception.baselines.dfnet.train --config cpu --data data/depth_train --val-data data/depth_test \
        --out assets/checkpoints/dfnet --threads 1
    python -m studies.depth_table --data data/depth_test --out assets/checkpoints/dfnet/table2.json
    python -m perception.baselines.spd.train --config cpu --data data/stereopose_train --out assets/checkpoints/spd \
        --threads 1
    python -m perception.baselines.keypose.train --config cpu --data data/stereopose_train \
        --out assets/checkpoints/keypose --threads 1
    python -m studies.speed.baseline_step_time --threads 1      # FLOPs and seconds per training step
"""
