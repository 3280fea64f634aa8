"""The observation speed bench's arm parsing and summaries (studies.render.speed_observation)."""
import pytest

from studies.render.speed_observation import STAGES, main, medians, parse_arm, with_other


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
