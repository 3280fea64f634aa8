import pytest

from perception.stereopose.config import (PRESETS, StereoPoseConfig, apply_overrides, get_config,
                                          validate_config)
from perception.stereopose.train import build_config, build_parser


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_presets_round_trip_through_json(name):
    config = get_config(name)
    again = StereoPoseConfig.from_json(config.to_json())
    assert again == config
    assert isinstance(again.model.decoder_channels, tuple)
    validate_config(config)


def test_paper_preset_is_the_published_setting():
    m = get_config("paper").model
    assert (m.crop_size, m.backbone_width, m.n_sample_points, m.n_prior_points) == (224, 64, 1024, 1024)
    w = get_config("paper").loss
    assert (w.w_epipolar, w.w_chamfer, w.w_nocs, w.w_entropy, w.w_deform) == (0.01, 5.0, 1.0, 1e-4, 0.01)
    assert m.back_view and m.parallax_attention and get_config("paper").loss.epipolar


def test_overrides_parse_json_values_and_reject_unknown_fields():
    config = apply_overrides(get_config("cpu"), ["train.lr=3e-4", "model.back_view=false",
                                                 "model.head_hidden=[64, 32]", "model.valid_mask=hard"])
    assert config.train.lr == 3e-4 and config.model.back_view is False
    assert config.model.head_hidden == (64, 32) and config.model.valid_mask == "hard"
    with pytest.raises(ValueError, match="existing field"):
        apply_overrides(get_config("cpu"), ["model.nonsense=1"])
    with pytest.raises(ValueError, match="integer"):
        apply_overrides(get_config("cpu"), ["model.crop_size=1.5"])
    with pytest.raises(ValueError, match="unknown field"):
        StereoPoseConfig.from_dict({"model": {"bogus": 1}})


def test_validation_names_the_bad_field():
    with pytest.raises(ValueError, match="decoder_channels"):
        validate_config(apply_overrides(get_config("cpu"), ["model.backbone_stride=32", "model.decoder_channels=[8]"]))
    with pytest.raises(ValueError, match="crop_size"):
        validate_config(apply_overrides(get_config("cpu"), ["model.crop_size=100"]))
    with pytest.raises(ValueError, match="unknown config"):
        get_config("gpu")


def test_cli_ablation_flags_flip_the_three_switches():
    args = build_parser().parse_args(["--data", "d", "--out", "o", "--no-back-view", "--no-parallax-attention",
                                      "--no-epipolar-loss", "--batch-size", "8", "--lr", "1e-3"])
    config = build_config(args)
    assert not config.model.back_view and not config.model.parallax_attention and not config.loss.epipolar
    assert config.train.batch_size == 8 and config.train.lr == 1e-3
    default = build_config(build_parser().parse_args(["--data", "d", "--out", "o"]))
    assert default.model.back_view and default.model.parallax_attention and default.loss.epipolar
