import os

import numpy as np
import pytest

from assets import SYMMETRIC
from perception.crops import CropBox
from perception.stereopose.datagen import generate
from perception.stereopose.crop_samples import DatagenConfig
from perception.stereopose.shards import NOCS_DIVISOR, read_manifest

CONFIG = DatagenConfig(split="train", seed=3, crop_size=32, width=160, height=120, fx=150.0, spp=2,
                       num_objects=(2, 3), min_pixels=40, scenes_per_shard=2, instances=1)


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    out = tmp_path_factory.mktemp("shards")
    generate(CONFIG, scenes=3, out=out)
    return out


def _samples(root):
    manifest = read_manifest(root)
    for shard in manifest.shards:
        with np.load(shard.path) as z:
            yield from ({k: z[k][i] for k in z.files} for i in range(z["scene"].shape[0]))


def test_manifest_lists_every_scene_once(data):
    manifest = read_manifest(data)
    assert manifest.crop_size == 32 and manifest.split == "train"
    ranges = [s.scenes for s in manifest.shards]
    assert ranges == [(0, 2), (2, 3)]
    assert manifest.samples > 0


def test_front_nocs_reprojects_to_the_crop_pixels_with_the_stored_pose(data):
    for sample in _samples(data):
        K, R, t, s = sample["K"].astype(float), sample["R"].astype(float), sample["t"].astype(float), float(sample["nocs_scale"])
        for side, shift in (("left", 0.0), ("right", float(sample["baseline"]))):
            mask = sample[f"{side}_mask"]
            ij = np.argwhere(mask)
            q = sample[f"{side}_front"][mask].astype(float) / NOCS_DIVISOR
            p = s * (q - 0.5) @ R.T + t - np.array([shift, 0, 0])
            uv = p @ K.T
            uv = uv[:, :2] / uv[:, 2:]
            expected = CropBox(*sample[f"crop_{side}"].astype(float)).to_full(ij, 32)
            assert np.median(np.linalg.norm(uv - expected, axis=1)) < 0.05
            if side == "left":  # the stored depth is the z of the front surface
                np.testing.assert_allclose(sample["left_depth"][mask], p[:, 2], atol=2e-4)
            assert np.all(sample[f"{side}_back"][mask] > 0) or side == "right"


def test_crops_share_rows_and_symmetric_yaw_faces_the_camera(data):
    seen = 0
    for sample in _samples(data):
        assert sample["crop_left"][1] == sample["crop_right"][1] and sample["crop_left"][2] == sample["crop_right"][2]
        R, t = sample["R"].astype(float), sample["t"].astype(float)
        assert abs(np.linalg.det(R) - 1) < 1e-4
        category = ("bottle", "cup", "mug")[int(sample["category"])]
        if SYMMETRIC[category]:
            to_camera = R.T @ (-t / np.linalg.norm(t))
            assert abs(to_camera[0]) < 1e-4 and to_camera[2] >= 0
            seen += 1
        points = sample["model_points"].astype(float)
        assert points.min() >= 0 and points.max() <= 1
    assert seen > 0


def test_rerun_resumes_and_regeneration_is_identical(data, tmp_path):
    before = {f: os.stat(data / f).st_mtime_ns for f in os.listdir(data) if f.endswith(".npz")}
    generate(CONFIG, scenes=3, out=data)
    assert {f: os.stat(data / f).st_mtime_ns for f in before} == before  # finished shards skipped
    os.remove(data / "shard-00001.npz")
    generate(CONFIG, scenes=3, out=tmp_path)
    generate(CONFIG, scenes=3, out=data)  # redoes only the missing shard
    for name in ("shard-00000.npz", "shard-00001.npz"):
        with np.load(data / name) as a, np.load(tmp_path / name) as b:
            for key in a.files:
                np.testing.assert_array_equal(a[key], b[key])


def test_plan_windows_merges_only_while_a_compile_costs_more_than_the_extra_pixels():
    from perception.stereopose.crop_samples import plan_windows

    overlapping = [((10, 10, 50, 50), 0), ((20, 15, 50, 50), 0)]
    assert plan_windows(overlapping, compile_px=1000) == [((10, 10, 60, 55), {0})]
    apart = [((0, 0, 20, 20), 0), ((400, 300, 20, 20), 1)]
    assert plan_windows(apart, compile_px=1000) == [((0, 0, 20, 20), {0}), ((400, 300, 20, 20), {1})]
    # one object's left and right windows: one pass renders both views over their union
    stereo = [((100, 50, 40, 40), 0), ((80, 50, 40, 40), 1)]
    assert plan_windows(stereo, compile_px=100_000) == [((80, 50, 60, 40), {0, 1})]
    assert plan_windows([((1, 2, 3, 4), 1)]) == [((1, 2, 3, 4), {1})]
