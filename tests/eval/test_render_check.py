"""The benchmark warns when a checkpoint was trained on other render settings than the run's."""
import re
import shutil

from envs.render_settings import read_render_settings, write_render_settings
from eval.bench.config import BenchmarkConfig
from eval.benchmark import check_estimators
from eval.render_check import render_setting_warnings, run_render_settings, trained_render_settings
from perception import make_estimator
from perception.baselines.keypose.estimator import KEYPOSE_CHECKPOINT


def test_run_settings_follow_the_benchmark_config():
    s = run_render_settings(BenchmarkConfig(spp=16, denoise=False, image_size=(320, 240)))
    assert s["spp"] == 16 and s["denoise"] is False and s["image_size"] == [320, 240]


def test_a_faster_denoiser_is_a_rendering_of_its_own_passed_to_the_env_and_warned_about(capsys):
    import pytest

    fast = BenchmarkConfig(estimators=("keypose",), denoise_quality="fast")
    assert run_render_settings(fast)["denoise_quality"] == "fast"
    assert fast.env_kwargs(ground_truth_maps=False)["denoise_quality"] == "fast"
    assert "denoise_quality" not in BenchmarkConfig().env_kwargs(ground_truth_maps=False)  # scene caches stay valid
    check_estimators(fast)
    (line,) = [l for l in capsys.readouterr().err.splitlines() if l.startswith("warning")]
    assert "denoise_quality=high" in line and "denoise_quality=fast" in line
    with pytest.raises(ValueError, match="denoise_quality must be one of"):
        BenchmarkConfig(denoise_quality="medium")


def test_keypose_on_another_rendering_warns_once_naming_both_settings(capsys):
    trained = read_render_settings(KEYPOSE_CHECKPOINT)
    spp, denoise = 2 * trained["spp"] + 1, not trained["denoise"]
    check_estimators(BenchmarkConfig(estimators=("keypose", "oracle"), spp=spp, denoise=denoise))
    lines = [l for l in capsys.readouterr().err.splitlines() if l.startswith("warning")]
    assert len(lines) == 1 and "'keypose'" in lines[0]
    for text in (f"spp={trained['spp']}", f"denoise={trained['denoise']}", f"spp={spp}", f"denoise={denoise}"):
        assert re.search(rf"(?<![\w]){text}\b", lines[0]), text     # not ir_spp=...


def test_matching_settings_give_no_warning_and_a_missing_record_does(tmp_path):
    copy = tmp_path / "keypose"
    shutil.copytree(KEYPOSE_CHECKPOINT, copy)
    config = BenchmarkConfig(estimators=("keypose",), spp=8, denoise=True)
    current = run_render_settings(config)
    write_render_settings(copy, current)
    estimator = make_estimator("keypose", checkpoint=str(copy))
    assert trained_render_settings(estimator) == {str(copy): current}
    assert render_setting_warnings({"keypose": estimator}, current) == []
    assert render_setting_warnings({"keypose": estimator}, dict(current, ir_spp=current["ir_spp"] + 1))
    (copy / "render_settings.json").unlink()
    estimator = make_estimator("keypose", checkpoint=str(copy))
    (line,) = render_setting_warnings({"keypose": estimator}, current)
    assert "records no render settings" in line


def test_stereopose_is_read_from_its_checkpoint_directory():
    estimator = make_estimator("stereopose")
    (settings,) = trained_render_settings(estimator).values()
    assert settings == read_render_settings(estimator.checkpoint)
    assert settings["spp"] == 4 and settings["denoise"] is True   # retrained on the env's rendering
    assert trained_render_settings(make_estimator("oracle")) == {}
