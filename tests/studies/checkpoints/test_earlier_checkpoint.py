"""An earlier commit's checkpoint unpacks with the render settings of its training data."""
import json
import subprocess

import pytest

from envs.render_settings import RAW_16SPP_RENDER, read_render_settings
from studies.checkpoints.earlier import main, trained_render_settings, unpack


def _repo_with_checkpoint(root):
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    ckpt = root / "assets" / "checkpoints" / "net"
    (ckpt / "snapshots").mkdir(parents=True)
    (ckpt / "model.pt").write_bytes(b"weights")
    (ckpt / "snapshots" / "ignored.pt").write_bytes(b"deeper")
    generator = {"width": 640, "height": 480, "spp": 16}
    (ckpt / "train.json").write_text(json.dumps({"data": {"generator": generator}}))
    git = ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(git + ["add", "-A"], check=True)
    subprocess.run(git + ["commit", "-qm", "c"], check=True)
    return ckpt


def test_a_raw_generator_gets_the_earlier_raw_rendering_and_a_denoised_one_its_own():
    raw = trained_render_settings({"data": {"generator": {"width": 320, "height": 240, "spp": 16}}})
    assert raw == {**RAW_16SPP_RENDER, "image_size": [320, 240]}
    denoised = trained_render_settings({"data": {"generator": {"width": 640, "height": 480, "spp": 4, "denoise": True}}})
    assert denoised["denoise"] is True and denoised["spp"] == 4 and denoised["sample_dark_lights"] is False
    with pytest.raises(ValueError, match="no data generator"):
        trained_render_settings({})


def test_unpack_writes_the_top_level_files_of_the_committed_directory(tmp_path, monkeypatch):
    _repo_with_checkpoint(tmp_path / "repo")
    names = unpack("HEAD", "assets/checkpoints/net", tmp_path / "out", repo=tmp_path / "repo")
    assert names == ["model.pt", "train.json"] and (tmp_path / "out" / "model.pt").read_bytes() == b"weights"
    with pytest.raises(ValueError, match="did not match"):
        unpack("HEAD", "assets/checkpoints/other", tmp_path / "out2", repo=tmp_path / "repo")
    monkeypatch.chdir(tmp_path / "repo")
    assert main(["--commit", "HEAD", "--path", "assets/checkpoints/net", "--out", str(tmp_path / "cli")]) == 0
    assert read_render_settings(tmp_path / "cli")["spp"] == 16
