import numpy as np
from scipy.spatial import ConvexHull

from assets import VhacdParams, collision_mesh, make_asset
from assets.collision import cache_key, read_obj_parts


def test_vhacd_result_is_cached_and_keeps_the_cavity(tmp_path, monkeypatch):
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path))
    cup = make_asset("cup", "test", 0)
    params = VhacdParams(resolution=60_000)
    first = collision_mesh(cup, params)
    second = collision_mesh(cup, params)
    assert not first.cache_hit and second.cache_hit
    assert first.path == second.path
    parts = read_obj_parts(first.path)
    assert len(parts) > 3
    hull_volume = sum(ConvexHull(p).volume for p in parts)
    assert hull_volume < 0.8 * cup.mesh.convex_hull.volume  # not a solid cylinder


def test_cache_key_depends_on_instance_and_parameters():
    a, b = make_asset("cup", "test", 0), make_asset("cup", "test", 1)
    assert cache_key(a, VhacdParams()) != cache_key(b, VhacdParams())
    assert cache_key(a, VhacdParams()) != cache_key(a, VhacdParams(resolution=50_000))
    assert cache_key(a, VhacdParams()) == cache_key(a, VhacdParams())


def test_meshes_above_the_face_budget_are_decimated_for_vhacd():
    import trimesh

    from assets.collision import decimated

    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.04)  # 20480 faces
    vertices, faces = decimated(sphere.vertices, sphere.faces, 2000)
    assert len(faces) <= 2000 and faces.max() < len(vertices)
    assert np.allclose(vertices.min(0), sphere.vertices.min(0), atol=2e-3)
    assert np.allclose(vertices.max(0), sphere.vertices.max(0), atol=2e-3)
    same_v, same_f = decimated(sphere.vertices, sphere.faces, len(sphere.faces))
    assert same_f is sphere.faces and same_v is sphere.vertices
