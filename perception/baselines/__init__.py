"""The paper's rivals as real estimators (issue 8), trained on the same simulated data.

Depth completion in the manner of TransCG's DFNet (`depth_data`, `dfnet`, `train_dfnet`,
`depth_eval`), an SPD-style RGB-D category-level estimator on completed / raw / ground-truth
depth (`spd_model`, `train_spd`, `umeyama_fit`, `spd_estimator`: `spd_completed`, `spd_raw`,
`spd_gtdepth`), and a KeyPose-style stereo keypoint estimator (`keypoints`, `keypose_model`,
`train_keypose`, `keypose_estimator`: `keypose`). Checkpoints live in `assets/checkpoints/<name>/`.
"""
