"""The TOD reader on hand-made one-frame datasets in the published layout, and its named errors."""
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from eval.bench.config import BenchmarkConfig
from eval.benchmark import main as benchmark_main
from eval.datasets import open_dataset, parse_spec
from eval.datasets.alignment import main as alignment_main, read_table
from eval.datasets.tod import (DAMAGED_FRAMES, AlignmentSource, TodDataset, TodError, TodFrame, handle_visible,
                               list_frames, read_frame)
from eval.records import read_records
from perception import Observation
from tests.eval.datasets import tod_fixture as fx

R_MESH_CANONICAL = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
"""Columns: canonical x = mesh +y (the handle), y = mesh +z (up), z = mesh +x."""


@pytest.fixture()
def root(tmp_path) -> Path:
    root = tmp_path / "data"
    fx.write_frame(root)
    return root


def test_a_frame_reads_as_the_env_observation_with_its_truth_in_the_canonical_frame(root):
    dataset = TodDataset(root)
    assert len(dataset) == 1 and dataset.name(0) == "mug_0/texture_1_pose_2/000003"
    obs_dict, info = dataset.read(0)
    obs = Observation.from_dict(obs_dict)
    assert obs.image_size == (fx.W, fx.H) and obs.slots() == [(1, "mug")]
    np.testing.assert_allclose(obs.K, [[fx.FX, 0, fx.CX], [0, fx.FY, fx.CY], [0, 0, 1]])
    assert obs.baseline == pytest.approx(fx.BASELINE)
    c0, r0, c1, r1 = fx.MASK_BOX
    assert (obs.instance_mask == 1).sum() == (c1 - c0) * (r1 - r0) and obs.instance_mask[r0, c0] == 1
    shift = round(fx.FX * fx.BASELINE / fx.OPAQUE_DEPTH)  # the right mask is the left one moved by Do's disparity
    assert np.array_equal(obs.instance_mask_right[:, :-shift], obs.instance_mask[:, shift:])
    assert obs.depth[r0, c0] == 0 and obs.depth[0, 0] == pytest.approx(0.7)
    np.testing.assert_allclose(obs.T_world_camera, np.linalg.inv(fx.CAM_T_WORLD), atol=1e-6)
    left = cv2.imread(str(root / "mug_0/texture_1_pose_2/000003_L.png"))
    assert np.array_equal(obs.left_rgb, left[:, :, ::-1])

    truth = info["objects"][0]
    R_expected = fx.R_CAM_MESH @ R_MESH_CANONICAL
    t_expected = fx.R_CAM_MESH @ np.array([0.0, 0.0125, 0.04]) + fx.T_CAM_MESH  # the box centre
    np.testing.assert_allclose(truth["R"], R_expected, atol=1e-5)
    np.testing.assert_allclose(truth["t"], t_expected, atol=1e-6)
    np.testing.assert_allclose(truth["extents"], [0.095, 0.08, 0.07], atol=1e-6)
    assert truth["category"] == "mug" and truth["instance"] == "mug_0" and truth["slot"] == 1
    assert np.array_equal(info["maps"]["depth_gt"], np.full((fx.H, fx.W), fx.OPAQUE_DEPTH, np.float32))


def test_open_dataset_takes_the_spec_and_filters_categories(root):
    assert len(open_dataset(f"tod:{root}", ("mug",))) == 1
    with pytest.raises(TodError, match="no frames of bottle"):
        open_dataset(f"tod:{root}", ("bottle",))
    for bad in ("tod:", "nyu:/x", str(root)):
        with pytest.raises(ValueError, match="expected KIND:PATH"):
            parse_spec(bad)


def test_damaged_frames_are_left_out_and_refused_by_name(tmp_path):
    root = tmp_path / "data"
    obj, sequence, frame = sorted(DAMAGED_FRAMES)[0].split("/")
    fx.write_frame(root, obj, sequence, frame)
    fx.write_frame(root, obj, sequence, "000011")
    assert [f.name for f in list_frames(root)] == [f"{obj}/{sequence}/000011"]
    with pytest.raises(TodError, match=f"{frame}_L.png: a known damaged frame"):
        read_frame(TodFrame(root, obj, sequence, frame), AlignmentSource(root))


def _read(root):
    return read_frame(list_frames(root)[0], AlignmentSource(root))


@pytest.mark.parametrize("name, damage, message", [
    ("000003_L.pbtxt", lambda p: p.write_text("kp_target {\n  transform {\n    element: 1.0\n"), "never closed"),
    ("000003_L.pbtxt", lambda p: p.write_text("kp_target {\n  transform: 1.0 2.0\n}\n"), "line 2"),
    ("data_params.pbtxt", lambda p: p.write_text("resx: 64\n"), "no 'camera' field"),
    ("000003_Dt.exr", lambda p: p.unlink(), "missing"),
    ("000003_Do.exr", lambda p: fx.write_depth(p, np.ones((fx.H, fx.W)), channel="Z"), r"no 'D' channel \(has Z\)"),
    ("000003_Dt.exr", lambda p: p.write_bytes(b"not an exr"), "not a readable OpenEXR file"),
    ("000003_R.png", lambda p: p.unlink(), "missing"),
    ("000003_mask.png", lambda p: cv2.imwrite(str(p), np.zeros((10, 10), np.uint8)), "expected 64x48"),
])
def test_every_malformed_file_is_a_one_line_error_naming_it(root, name, damage, message):
    path = root / "mug_0" / "texture_1_pose_2" / name
    damage(path)
    with pytest.raises(TodError, match=message) as caught:
        _read(root)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)


def test_an_object_without_alignment_names_the_command(root):
    (root.parent / "objects" / "mug_0.obj").unlink()
    with pytest.raises(TodError, match="object mug_0: no alignment .* python -m eval.datasets.alignment"):
        _read(root)


def test_a_keypoint_count_that_is_not_the_objects_is_refused(root):
    path = root / "mug_0" / "texture_1_pose_2" / "000003_L.pbtxt"
    text = path.read_text()
    path.write_text(text[:text.rindex("  keypoints {")] + "}\n")
    with pytest.raises(TodError, match="2 keypoints, object mug_0 has 3"):
        _read(root)


def test_the_alignment_command_writes_the_table_the_reader_prefers(root, tmp_path, capsys):
    table = root / "tod_alignment.json"
    assert alignment_main(["--objects", str(root.parent / "objects"), "--out", str(table)]) == 0
    entry = read_table(table)["mug_0"]
    np.testing.assert_allclose(entry.R_mesh_canonical, R_MESH_CANONICAL, atol=1e-12)
    np.testing.assert_allclose(entry.t_mesh_canonical, [0.0, 0.0125, 0.04], atol=1e-9)
    (root.parent / "objects" / "mug_0.obj").unlink()  # the table alone is enough now
    _, info = _read(root)
    np.testing.assert_allclose(info["objects"][0]["extents"], [0.095, 0.08, 0.07], atol=1e-6)
    assert alignment_main(["--objects", str(tmp_path / "nowhere")]) == 2
    assert "error: " in capsys.readouterr().err


@pytest.mark.slow
def test_the_benchmark_scores_tod_frames_and_stops_at_a_broken_one_keeping_the_rest(tmp_path, capsys):
    root = tmp_path / "data"
    fx.write_frame(root, frame="000003")
    fx.write_frame(root, frame="000004")
    broken = root / "mug_0" / "texture_1_pose_2" / "000004_L.pbtxt"
    broken.write_text("kp_target {\n")
    out = tmp_path / "bench"
    args = ["--dataset", f"tod:{root}", "--estimators", "oracle", "--qualitative", "1", "--min-pixels", "10",
            "--out", str(out)]
    assert benchmark_main(args) == 2
    err = capsys.readouterr().err
    assert f"error: {broken}: not a text protobuf" in err
    records = read_records(out / "records.jsonl")  # the frame before the broken one is committed
    assert [(r["scene"], r["object"], r["grasp"]) for r in records] == [("mug_0/texture_1_pose_2/000003", 1, None)]
    broken.write_text(fx.target_text())
    assert benchmark_main(args) == 0  # resumes with the repaired frame
    records = read_records(out / "records.jsonl")
    assert [r["scene"] for r in records] == ["mug_0/texture_1_pose_2/000003", "mug_0/texture_1_pose_2/000004"]
    metrics = json.loads((out / "metrics.json").read_text())["splits"]["all"]["oracle"]
    assert metrics["10deg5cm"] == 100.0 and metrics["n_gt"] == 2
    assert (out / "qualitative" / "mug_0_texture_1_pose_2_000003.png").is_file()


def test_dataset_options_that_need_the_simulator_are_refused(root, capsys):
    assert benchmark_main(["--dataset", f"tod:{root}", "--mode", "clear", "--out", str(root / "x")]) == 2
    assert "--dataset is pose only" in capsys.readouterr().err
    with pytest.raises(ValueError, match="pose only"):
        BenchmarkConfig(dataset=f"tod:{root}", grasp=True)


@pytest.mark.parametrize("yaw_deg, visible", [(180, True), (0, False), (60, True)])
def test_a_mugs_handle_is_hidden_only_behind_its_body(yaw_deg, visible):
    # camera looks along +z at a mug 0.5 m away; canonical y up = camera -y; the handle along x
    keypoints = np.array([[0.0, 0.04, 0.0], [0.0, -0.04, 0.0], [0.06, 0.0, 0.0]])
    yaw = np.radians(yaw_deg)  # 0: handle pointing away from the camera (+z), 180: towards it
    R_yaw = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    R = np.array([[0.0, 0, 1], [0, -1, 0], [1, 0, 0]]) @ R_yaw
    assert handle_visible(R, np.array([0, 0, 0.5]), keypoints, np.array([0.1, 0.08, 0.07])) == visible
