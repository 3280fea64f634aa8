"""Render-settings records beside checkpoints (envs.render_settings)."""
import json
from pathlib import Path

import pytest

from envs.mitsuba_scene import RenderConfig
from envs.render_settings import (RAW_16SPP_RENDER, KEYS, describe, differences, generator_render_settings,
                                  read_render_settings, render_settings, write_render_settings)

CHECKPOINTS = sorted((Path(__file__).resolve().parents[2] / "assets" / "checkpoints").iterdir())


def test_settings_of_a_config_name_every_key():
    s = render_settings(RenderConfig(width=320, height=240, spp=8, denoise=False, sampler="multijitter"))
    assert tuple(s) == KEYS
    assert s["image_size"] == [320, 240] and s["spp"] == 8 and s["denoise"] is False and s["sampler"] == "multijitter"
    json.dumps(s)


def test_round_trip_and_differences(tmp_path):
    s = render_settings(RenderConfig())
    write_render_settings(tmp_path, s, note="test")
    assert read_render_settings(tmp_path) == s
    assert read_render_settings(tmp_path / "nothing_here") is None
    changed = dict(s, spp=s["spp"] + 1, image_size=tuple(s["image_size"]))
    assert differences(s, changed) == {"spp": (s["spp"], s["spp"] + 1)}  # a tuple size equals a list
    assert "spp=" in describe(changed)
    with pytest.raises(ValueError, match="unknown render settings"):
        write_render_settings(tmp_path, {"gamma": 2.2})
    (tmp_path / "render_settings.json").write_text("{not json")
    with pytest.raises(ValueError, match="not a render-settings record"):
        read_render_settings(tmp_path)


@pytest.mark.parametrize("checkpoint", CHECKPOINTS, ids=lambda p: p.name)
def test_every_shipped_checkpoint_records_the_rendering_of_its_training_data(checkpoint):
    recorded = read_render_settings(checkpoint)
    generator = json.loads((checkpoint / "train.json").read_text())["data"]["generator"]
    assert recorded["spp"] == generator["spp"] and recorded["image_size"] == [generator["width"], generator["height"]]
    if "denoise" in generator:  # trained on denoised data: written by the training loop, today's defaults
        written = generator_render_settings(generator)
        assert recorded == {k: v for k, v in written.items() if k in recorded}  # keys added later are implied
        assert not differences(recorded, written)
        current = differences(recorded, render_settings(RenderConfig()))
        if checkpoint.name == "segmenter":  # resizes every view to its input: trained on renders at that size
            current.pop("image_size", None)
        assert not current
    else:                       # they predate today's defaults
        assert recorded == RAW_16SPP_RENDER
        assert differences(recorded, render_settings(RenderConfig()))


def test_a_record_without_the_later_keys_differs_from_a_faster_rendering():
    old = {k: v for k, v in render_settings(RenderConfig()).items() if k not in ("ir_scale", "denoise_quality")}
    assert not differences(old, render_settings(RenderConfig()))
    assert differences(old, render_settings(RenderConfig(denoise_quality="fast"))) == {"denoise_quality": ("high", "fast")}
    assert differences(old, render_settings(RenderConfig(ir_scale=2))) == {"ir_scale": (1, 2)}
    raw = dict(old, denoise=False)
    assert differences(raw, render_settings(RenderConfig(denoise=False))) == {}
