"""StereoPose (paper §III): the network, its losses, configs, shard loader and training.

    from perception.stereopose import StereoPoseNet, get_config, load_model
    net = StereoPoseNet(get_config("cpu"))

Modules: config (presets, JSON), backbone (ResNet-18 + PSP), attention (parallax attention),
layers/head (SPD-style prior deformation), model, geometry/losses, shards/preprocess/data
(loader), crop_samples/datagen (training data and its command), checkpoint, training_task/train
(the training command), evaluate_nocs (NOCS error), estimator, solver*, pose_score, yaw.
"""
from perception.stereopose.checkpoint import CheckpointError, load_model, save_checkpoint
from perception.stereopose.config import StereoPoseConfig, apply_overrides, get_config
from perception.stereopose.losses import StereoPoseLoss
from perception.stereopose.model import StereoPoseNet, count_parameters

__all__ = ["StereoPoseNet", "StereoPoseConfig", "StereoPoseLoss", "get_config", "apply_overrides",
           "load_model", "save_checkpoint", "CheckpointError", "count_parameters"]
