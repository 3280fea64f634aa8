"""Shipped V-HACD hulls of the test instances: used on a fresh machine only for the geometry and
settings they were made from; the warm-up decomposes the rest once, with a progress bar."""
import dataclasses

import numpy as np
from scipy.spatial import ConvexHull

from assets import VhacdParams, collision_mesh, make_asset
from assets.collision import COLLISION_FACE_BUDGET, read_obj_parts
from assets.shipped_hulls import fingerprint, shipped_names, shipped_obj, write_archive
from assets.warm_cache import instances, warm

PARAMS = dataclasses.asdict(VhacdParams())


def test_every_test_instance_ships_a_hull_that_matches_its_geometry():
    items = instances(("bottle", "cup", "mug"), "test")
    assert {f"{c}-{s}-{i:03d}" for c, s, i in items} <= shipped_names()
    for item in items:
        asset = make_asset(*item)
        assert shipped_obj(asset.name, asset.vertices, asset.faces, PARAMS, COLLISION_FACE_BUDGET), asset.name


def test_a_fresh_cache_takes_the_shipped_hull_and_it_keeps_the_cavity(tmp_path, monkeypatch):
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path))
    cup = make_asset("cup", "test", 4)
    mesh = collision_mesh(cup)
    assert mesh.shipped and mesh.cache_hit and mesh.path.parent == tmp_path / "vhacd"
    parts = read_obj_parts(mesh.path)
    assert len(parts) > 3
    assert sum(ConvexHull(p).volume for p in parts) < 0.8 * cup.mesh.convex_hull.volume
    points = np.concatenate(parts)
    assert np.allclose(points.min(0), cup.vertices.min(0), atol=5e-3)
    assert np.allclose(points.max(0), cup.vertices.max(0), atol=5e-3)
    again = collision_mesh(cup)
    assert again.cache_hit and not again.shipped and again.path == mesh.path


def test_an_entry_is_used_only_for_its_geometry_and_settings(tmp_path):
    mug = make_asset("mug", "test", 1)
    path = write_archive({mug.name: ("o hull\nv 0 0 0\n", fingerprint(mug.vertices, mug.faces))}, PARAMS,
                         COLLISION_FACE_BUDGET, tmp_path / "hulls.npz")
    assert shipped_obj(mug.name, mug.vertices, mug.faces, PARAMS, COLLISION_FACE_BUDGET, path) == "o hull\nv 0 0 0\n"
    assert shipped_obj(mug.name, mug.vertices * 1.001, mug.faces, PARAMS, COLLISION_FACE_BUDGET, path) is None
    assert shipped_obj(mug.name, mug.vertices[:-1], mug.faces, PARAMS, COLLISION_FACE_BUDGET, path) is None
    assert shipped_obj(mug.name, mug.vertices, mug.faces, {**PARAMS, "depth": 5}, COLLISION_FACE_BUDGET, path) is None
    assert shipped_obj(mug.name, mug.vertices, mug.faces, PARAMS, 1000, path) is None
    assert shipped_obj("cup-test-000", mug.vertices, mug.faces, PARAMS, COLLISION_FACE_BUDGET, path) is None
    assert shipped_obj(mug.name, mug.vertices, mug.faces, PARAMS, COLLISION_FACE_BUDGET, tmp_path / "none.npz") is None
    # a last-bit difference (another CPU's maths library) still matches
    assert shipped_obj(mug.name, np.nextafter(mug.vertices, 1.0), mug.faces, PARAMS, COLLISION_FACE_BUDGET, path)


def test_warm_decomposes_only_what_is_neither_cached_nor_shipped(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path))
    items = [("cup", "test", 0), ("cup", "test", 1), ("bottle", "train", 7)]
    first = warm(items, workers=1)
    assert (first.built, first.shipped, first.cached) == (1, 2, 0)
    assert "collision hulls" in capsys.readouterr().err  # the progress bar of the one decomposition
    assert list((tmp_path / "vhacd").glob("bottle-train-007-*.obj"))
    second = warm(items, workers=1)
    assert (second.built, second.shipped, second.cached) == (0, 2, 1)
    assert "1 built, 2 shipped, 0 cached" in first.line()
