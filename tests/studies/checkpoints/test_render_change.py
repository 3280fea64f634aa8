"""The render-change study's verdict and its input checks."""
from studies.checkpoints.render_change import main, verdict


def test_a_change_is_no_worse_only_when_every_interval_stays_above_the_margin():
    assert verdict({"10deg5cm": {"ci95": [-2.5, 1.0]}, "3D50": {"ci95": [-1.0, 2.0]}}, 3.0)["no_worse"]
    assert not verdict({"10deg5cm": {"ci95": [-3.5, 1.0]}, "3D50": {"ci95": [-1.0, 2.0]}}, 3.0)["no_worse"]


def test_bad_arguments_are_refused_before_any_rendering(tmp_path, capsys):
    assert main(["--estimator", "stereopose", "--checkpoint", str(tmp_path), "--set", "denoise_quality=fast"]) == 2
    assert "no model.pt" in capsys.readouterr().err
    (tmp_path / "model.pt").write_bytes(b"x")
    assert main(["--estimator", "stereopose", "--checkpoint", str(tmp_path), "--set", "denoise_quality"]) == 2
    assert "FIELD=VALUE" in capsys.readouterr().err
