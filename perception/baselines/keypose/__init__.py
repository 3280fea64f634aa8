"""KeyPose-style stereo keypoint estimator: network, data, loss, pose fit and score, training."""
