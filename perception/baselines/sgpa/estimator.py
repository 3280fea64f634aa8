"""SGPA-style RGB-D category-level estimators: SPD's estimators (`spd_estimator`: crops, depth
points, RANSAC + Umeyama, extents) on the SGPA network, with the same three depth sources:

- `sgpa_completed`: DFNet-completed sensor depth ("TransCG + SGPA");
- `sgpa_raw`: the raw active-stereo depth;
- `sgpa_gtdepth`: the exact depth (privileged, `uses_ground_truth = True`; call as
  `estimate(obs, ground_truth=info)` with `info` from an env made with `ground_truth_maps=True`).

The default checkpoint is assets/checkpoints/sgpa, made by `MAKE_SGPA`.
"""
from __future__ import annotations

from pathlib import Path

from perception.baselines.sgpa.config import SGPAConfig
from perception.baselines.sgpa.model import SGPANet
from perception.baselines.spd.estimator import SPDEstimator
from perception.training.checkpoint import CHECKPOINT_ROOT

SGPA_CHECKPOINT = CHECKPOINT_ROOT / "sgpa"
MAKE_SGPA = ("python -m perception.stereopose.datagen --split train --scenes 2000 --out data/stereopose_train --workers 2 && "
             "python -m perception.baselines.sgpa.train --config cpu --data data/stereopose_train "
             "--out assets/checkpoints/sgpa")


class SGPAEstimator(SPDEstimator):
    """SGPA-style estimator on completed or raw sensor depth; see the module docstring."""

    family = "sgpa"
    config_class = SGPAConfig
    network = staticmethod(lambda config: SGPANet(config.model))
    make_command = MAKE_SGPA

    def __init__(self, depth_source: str = "raw", checkpoint: str | Path = SGPA_CHECKPOINT, **kwargs):
        super().__init__(depth_source=depth_source, checkpoint=checkpoint, **kwargs)


class GroundTruthDepthSGPA(SGPAEstimator):
    """`sgpa_gtdepth`: the SGPA network on the exact depth — labelled privileged (uses_ground_truth)."""

    uses_ground_truth = True

    def __init__(self, **kwargs):
        super().__init__(depth_source="gt", **kwargs)


def sgpa_completed(**kwargs) -> SGPAEstimator:
    """TransCG + SGPA: the SGPA network on DFNet-completed depth."""
    return SGPAEstimator(depth_source="completed", **kwargs)


def sgpa_raw(**kwargs) -> SGPAEstimator:
    """The SGPA network on the raw active-stereo depth."""
    return SGPAEstimator(depth_source="raw", **kwargs)


def sgpa_gtdepth(**kwargs) -> GroundTruthDepthSGPA:
    """The SGPA network on ground-truth depth (privileged upper bound)."""
    return GroundTruthDepthSGPA(**kwargs)
