import subprocess
import sys

import numpy as np
import pytest

from assets import CATEGORIES, DEFAULT_COUNTS, make_asset
from assets.categories import check_category
from assets.instance import instance_seed

ALL = [(c, s, i) for c in CATEGORIES for s, n in DEFAULT_COUNTS.items() for i in range(n)]


@pytest.mark.parametrize("category,split,index", ALL)
def test_instance_is_a_watertight_solid_in_its_canonical_frame(category, split, index):
    asset = make_asset(category, split, index)
    mesh = asset.mesh
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0
    assert mesh.body_count == 1
    centre = 0.5 * (asset.vertices.max(0) + asset.vertices.min(0))
    assert np.abs(centre).max() < 1e-6
    assert asset.nocs_scale == pytest.approx(np.linalg.norm(asset.extents))
    q = asset.to_nocs(asset.vertices)
    assert q.min() >= 0 and q.max() <= 1


@pytest.mark.parametrize("index", range(DEFAULT_COUNTS["test"]))
def test_revolved_categories_are_round_about_y(index):
    for category in ("bottle", "cup"):
        ext = make_asset(category, "test", index).extents
        assert ext[0] == pytest.approx(ext[2], rel=1e-3)
        assert ext[1] > 0.05


@pytest.mark.parametrize("split,index", [(s, i) for s, n in DEFAULT_COUNTS.items() for i in range(n)])
def test_mug_handle_points_along_plus_x(split, index):
    asset = make_asset("mug", split, index)
    handle = asset.part_labels == 1
    assert handle.sum() > 100
    centroids = asset.vertices[asset.faces].mean(1)
    # The handle sits beyond the body on +x and is centred on the z = 0 plane.
    assert centroids[handle, 0].min() > centroids[~handle, 0].mean()
    assert np.abs(centroids[handle, 2].mean()) < 1e-3
    assert asset.extents[0] > asset.extents[2] + 0.01


def test_wall_thickness_is_realistic():
    for category in CATEGORIES:
        for index in range(5):
            wall = make_asset(category, "train", index).params["wall"]
            assert 0.0015 <= wall <= 0.004


def test_splits_are_disjoint_and_instances_distinct():
    hashes = {}
    for category, split, index in ALL:
        h = make_asset(category, split, index).mesh_hash
        assert h not in hashes, f"{category}/{split}/{index} duplicates {hashes.get(h)}"
        hashes[h] = (category, split, index)
    seeds = {instance_seed(c, s, i) for c, s, i in ALL}
    assert len(seeds) == len(ALL)


def test_same_index_gives_byte_identical_mesh_in_a_fresh_process():
    code = ("from assets import make_asset; import sys; "
            "sys.stdout.write(' '.join(make_asset(c, 'test', 2).mesh_hash for c in ('bottle', 'cup', 'mug')))")
    fresh = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    make_asset.cache_clear()
    here = [make_asset(c, "test", 2).mesh_hash for c in ("bottle", "cup", "mug")]
    assert fresh == here


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="unknown category 'bowl'"):
        make_asset("bowl", "train", 0)
    with pytest.raises(ValueError, match="unknown split"):
        make_asset("cup", "val", 0)
    with pytest.raises(ValueError, match=">= 0"):
        make_asset("cup", "train", -1)
    assert check_category("mug") == 2
