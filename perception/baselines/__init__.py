"""The paper's rivals as real estimators, trained on the same simulated data, one package each.

- `dfnet`: depth completion in the manner of TransCG's DFNet (the `_completed` estimators' first step);
- `spd`: an SPD-style RGB-D category-level estimator on completed / raw / ground-truth depth
  (`spd_completed`, `spd_raw`, `spd_gtdepth`, with `perception.similarity`);
- `sgpa`: the SGPA-style variant with its adapted prior (`sgpa_completed`, `sgpa_raw`, `sgpa_gtdepth`);
- `keypose`: a KeyPose-style stereo keypoint estimator (`keypose`);
- `crop_points`, `crop_shards`, `shard_stream`: the crop samples they share with StereoPose.

Checkpoints live in `assets/checkpoints/<name>/`; docs/training.md gives the commands that made
them, e.g. (CPU presets; `--threads 1` is fastest on a busy machine):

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
