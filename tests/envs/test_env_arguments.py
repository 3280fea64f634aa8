"""Bad env arguments are ValueErrors naming the argument, raised when the env is built."""
import numpy as np
import pytest

from envs.env_arguments import check_env_arguments, mask_source
from envs.transparent_grasp_env import TransparentGraspEnv

GOOD = dict(categories=("cup",), split="test", num_objects=(1, 2), image_size=(96, 72), fx=None, baseline=0.12,
            max_objects=6, mask_noise_px=0)


@pytest.mark.parametrize("key, value, message", [
    ("baseline", 0.0, "baseline"), ("baseline", -0.1, "baseline"), ("baseline", float("nan"), "baseline"),
    ("baseline", 100.0, "baseline"), ("fx", -600.0, "fx"), ("fx", 0.0, "fx"), ("fx", float("inf"), "fx"),
    ("mask_noise_px", -3, "mask_noise_px"), ("mask_noise_px", 1.5, "mask_noise_px"),
    ("num_objects", 2.7, "num_objects"), ("num_objects", (3, 1), "lo <= hi"), ("num_objects", 0, "num_objects"),
    ("num_objects", (1, 9), "num_objects"), ("num_objects", (1, 2, 3), "num_objects"),
    ("image_size", (0, 0), "image_size width"), ("image_size", (96, -1), "image_size height"),
    ("image_size", (96.5, 72), "image_size width"), ("image_size", (96,), "image_size"),
    ("categories", (), "at least one"), ("categories", ("bowl",), "bowl"), ("split", "val", "split"),
    ("max_objects", 0, "max_objects"), ("max_objects", 300, "max_objects"), ("baseline", True, "baseline"),
])
def test_bad_arguments_are_named(key, value, message):
    with pytest.raises(ValueError, match=message):
        check_env_arguments(**{**GOOD, key: value})


def test_good_arguments_are_normalised():
    args = check_env_arguments(**{**GOOD, "categories": "mug", "num_objects": np.int64(3), "fx": 300})
    assert args.categories == ("mug",) and args.num_objects == (3, 3) and args.fx == 300.0
    assert check_env_arguments(**GOOD).fx == pytest.approx(600.0 * 96 / 640)


@pytest.mark.parametrize("kwargs, message", [
    (dict(image_size=[0, 0]), "image_size"), (dict(categories=[]), "categories"), (dict(spp=0), "spp"),
    (dict(spp=2.5), "spp"), (dict(baseline=float("nan")), "baseline"), (dict(render_backend="vulkan"), "render_backend"),
    (dict(ground_truth_maps="yes"), "ground_truth_maps"), (dict(num_objects=2.7), "num_objects"),
    (dict(masks="GT"), "masks must be one of 'gt', 'learned'"), (dict(masks=None), "masks must be"),
    (dict(masks=["gt"]), "masks must be"), (dict(masks="learned", mask_noise_px=2), "mask_noise_px .* masks='gt'"),
])
def test_the_env_refuses_bad_arguments_when_built(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TransparentGraspEnv(**{"image_size": (96, 72), "spp": 2, **kwargs})


def test_mask_sources_are_named_and_the_default_is_the_renderers():
    assert mask_source("gt") == "gt" and mask_source("learned") == "learned" and mask_source("gt", 3) == "gt"
    env = TransparentGraspEnv(image_size=(96, 72), spp=2)
    assert env.masks == "gt" and env.segmenter is None and "slot_score" not in env.observation_space.spaces
    env.close()
