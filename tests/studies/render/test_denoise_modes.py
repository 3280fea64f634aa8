"""The denoiser-mode summary pairs each mode with "high" scene by scene."""
import pytest

from studies.render.denoise_modes import summarize


def test_the_summary_pairs_every_mode_against_high_per_scene():
    rows = [{"scene": 0, "quality": "high", "psnr_all": 30.0, "psnr_glass": 20.0},
            {"scene": 0, "quality": "balanced", "psnr_all": 30.0, "psnr_glass": 20.0},
            {"scene": 0, "quality": "fast", "psnr_all": 29.0, "psnr_glass": 19.5},
            {"scene": 1, "quality": "high", "psnr_all": 28.0, "psnr_glass": 18.0},
            {"scene": 1, "quality": "balanced", "psnr_all": 28.0, "psnr_glass": 18.0},
            {"scene": 1, "quality": "fast", "psnr_all": 28.0, "psnr_glass": 18.3}]
    summary = summarize(rows)
    assert summary["high"]["glass_minus_high"] == 0.0
    assert summary["fast"]["glass_minus_high"] == pytest.approx(-0.1)
    assert summary["fast"]["psnr_all"] == pytest.approx(28.5) and summary["balanced"]["psnr_glass"] == pytest.approx(19.0)
