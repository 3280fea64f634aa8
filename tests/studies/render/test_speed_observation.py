"""The observation speed bench's arm parsing and summaries (studies.render.speed_observation)."""
import numpy as np
import pytest

from studies.render.speed_observation import (STAGES, compare_observations, differences, main, medians, parse_arm,
                                              with_other)


def test_an_arm_names_a_checkout_and_render_config_fields(tmp_path):
    assert parse_arm("fast=@denoise_quality=fast,ir_spp=2,denoise=false") == \
        ("fast", "", {"denoise_quality": "fast", "ir_spp": 2, "denoise": False})
    (tmp_path / "envs").mkdir()
    (tmp_path / "envs" / "transparent_grasp_env.py").write_text("")
    assert parse_arm(f"before={tmp_path}") == ("before", str(tmp_path.resolve()), {})
    for bad in ("nolabel", "=x", "a=@ir_spp", f"a={tmp_path / 'elsewhere'}"):
        with pytest.raises(ValueError):
            parse_arm(bad)


def test_other_is_what_the_stages_leave_and_medians_skip_missing_keys():
    rows = [with_other({**{k: 0.1 for k in STAGES}, "total": 1.0, "load_1min": 2.0}),
            with_other({**{k: 0.2 for k in STAGES}, "total": 2.0, "load_1min": 4.0})]
    assert rows[0]["other"] == pytest.approx(1.0 - 0.1 * len(STAGES))
    m = medians(rows)
    assert m["total"] == pytest.approx(1.5) and m["load_1min"] == pytest.approx(3.0) and "total_cpu" not in m


def test_bad_options_stop_with_an_error(capsys):
    for argv in (["--seeds", "0"], ["--arm", "after=@ir_spp=2"], ["--arm", "x"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        assert "error:" in capsys.readouterr().err


def _observation(rng, size=(6, 8)):
    mask = np.zeros(size, np.uint8)
    mask[2:4, 2:6] = 1
    depth = rng.uniform(0.3, 1.0, size).astype(np.float32)
    depth[0, 0] = np.nan
    return {"left_rgb": rng.integers(0, 256, (*size, 3), dtype=np.uint8),
            "right_rgb": rng.integers(0, 256, (*size, 3), dtype=np.uint8), "depth": depth, "instance_mask": mask}


def test_observations_compare_by_values_depth_and_glass_psnr():
    a = _observation(np.random.default_rng(0))
    same = compare_observations(a, {k: v.copy() for k, v in a.items()})
    assert same["rgb_values_differing"] == 0 and same["depth_pixels_differing"] == 0  # NaN equals NaN
    assert same["glass_psnr_db"] is None and same["rgb_values"] == 2 * 6 * 8 * 3
    b = {k: v.copy() for k, v in a.items()}
    b["left_rgb"][2, 2, 0] = (int(a["left_rgb"][2, 2, 0]) + 4) % 256   # a glass pixel
    b["right_rgb"][0, 7, 1] = (int(a["right_rgb"][0, 7, 1]) + 1) % 256  # not glass: no PSNR change
    b["depth"][1, 1] += 0.01
    d = compare_observations(a, b)
    assert d["rgb_values_differing"] == 2 and d["depth_pixels_differing"] == 1
    assert d["rgb_max_difference"] in (4, 252) and d["rgb_max_difference"] >= 1
    glass_values = 2 * 8 * 3
    expected = 10 * np.log10(255.0 ** 2 / (d["rgb_max_difference"] ** 2 / glass_values))
    assert d["glass_psnr_db"] == pytest.approx(expected)
    with pytest.raises(ValueError, match="different sizes"):
        compare_observations(a, _observation(np.random.default_rng(1), size=(4, 4)))


def test_differences_sum_the_seeds_and_skip_equal_glass():
    rows = [{"vs_after": {"rgb_values_differing": 3, "rgb_values": 10, "depth_pixels_differing": 0,
                          "rgb_max_difference": 1, "glass_psnr_db": 90.0}},
            {"vs_after": {"rgb_values_differing": 0, "rgb_values": 10, "depth_pixels_differing": 2,
                          "rgb_max_difference": 0, "glass_psnr_db": None}}]
    assert differences(rows) == {"rgb_values_differing": 3, "rgb_values": 20, "depth_pixels_differing": 2,
                                 "rgb_max_difference": 1, "glass_psnr_db_min": 90.0}
    assert differences(rows[1:])["glass_psnr_db_min"] is None
