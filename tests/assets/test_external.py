import sys

import numpy as np
import pytest
import trimesh

from assets import MeshFileError, load_mesh_asset, make_asset


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl", ".glb"])
def test_roundtrip_of_a_generated_mug_in_every_format(tmp_path, suffix):
    mug = make_asset("mug", "test", 1)
    path = tmp_path / f"mug{suffix}"
    mug.mesh.export(path)
    loaded = load_mesh_asset(path, "mug")
    np.testing.assert_allclose(loaded.extents, mug.extents, atol=1e-6)
    assert np.abs(0.5 * (loaded.vertices.max(0) + loaded.vertices.min(0))).max() < 1e-9
    assert loaded.split == "external" and loaded.category == "mug"
    # Handle labels found geometrically agree with the generator's labels for most faces.
    centroid = lambda a: a.vertices[a.faces].mean(1)  # noqa: E731
    far = centroid(loaded)[loaded.part_labels == 1]
    assert len(far) > 100 and far[:, 0].min() > 0


def test_rotation_and_scale_bring_a_z_up_mm_file_into_the_canonical_frame(tmp_path):
    cup = make_asset("cup", "test", 2)
    y_to_z = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], float)  # canonical -> z-up file
    path = tmp_path / "cup_mm.stl"
    trimesh.Trimesh(cup.vertices @ y_to_z.T * 1000, cup.faces).export(path)
    loaded = load_mesh_asset(path, "cup", rotation=y_to_z.T, scale=0.001)
    np.testing.assert_allclose(loaded.extents, cup.extents, atol=1e-6)


def test_bad_files_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown category"):
        load_mesh_asset(tmp_path / "x.obj", "teapot")
    with pytest.raises(MeshFileError, match="no such file"):
        load_mesh_asset(tmp_path / "missing.obj", "cup")
    with pytest.raises(MeshFileError, match="unsupported mesh format"):
        load_mesh_asset(tmp_path / "cup.fbx", "cup")
    garbage = tmp_path / "garbage.glb"
    garbage.write_bytes(b"\x00\x01 this is not a mesh")
    with pytest.raises(MeshFileError, match="unreadable"):
        load_mesh_asset(garbage, "cup")
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing here\n")
    with pytest.raises(MeshFileError, match="(no triangles|unreadable)"):
        load_mesh_asset(empty, "cup")
    open_box = trimesh.creation.box((0.05, 0.1, 0.05))
    open_box.faces = open_box.faces[:-2]
    hole = tmp_path / "open.stl"
    open_box.export(hole)
    with pytest.raises(MeshFileError, match="not watertight"):
        load_mesh_asset(hole, "cup")
    assert load_mesh_asset(hole, "cup", require_watertight=False).faces.shape[0] == 10
    tiny = tmp_path / "tiny.stl"
    trimesh.creation.box((0.05, 0.1, 0.05)).export(tiny)
    with pytest.raises(MeshFileError, match="implausible size"):
        load_mesh_asset(tiny, "cup", scale=0.001)
    flat = tmp_path / "flat.ply"
    trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], [[0, 1, 2]]).export(flat)
    with pytest.raises(MeshFileError, match="(degenerate|not watertight)"):
        load_mesh_asset(flat, "cup")


def test_nan_vertices_and_non_positive_scales_are_named(tmp_path):
    nan = tmp_path / "nan.obj"
    box = trimesh.creation.box((0.05, 0.1, 0.05))
    lines = [f"v {x} {y} {z}" for x, y, z in box.vertices] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in box.faces]
    lines[3] = "v nan 0.05 0.025"
    nan.write_text("\n".join(lines) + "\n")
    with pytest.raises(MeshFileError, match="non-finite"):
        load_mesh_asset(nan, "cup")
    good = tmp_path / "box.stl"
    box.export(good)
    for scale in (-1.0, 0.0, float("nan")):
        with pytest.raises(ValueError, match="scale must be a positive finite number"):
            load_mesh_asset(good, "cup", scale=scale)


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".stl"])
def test_a_text_mesh_with_latin1_bytes_loads_without_charset_detection(tmp_path, monkeypatch, suffix):
    """A comment or name in Latin-1 (not valid UTF-8) loads as the same mesh, also where trimesh's
    optional charset detector is not installed."""
    monkeypatch.setitem(sys.modules, "charset_normalizer", None)  # an install without it
    cup = make_asset("cup", "test", 2)
    clean = tmp_path / f"clean{suffix}"
    if suffix == ".stl":
        clean.write_text(trimesh.exchange.stl.export_stl_ascii(cup.mesh))
    else:
        cup.mesh.export(clean, **({"encoding": "ascii"} if suffix == ".ply" else {}))
    data = clean.read_bytes()
    after_format = data.index(b"\n", data.index(b"\n") + 1) + 1  # a PLY comment follows its format line
    word = "mod\xe8le".encode("latin-1")
    latin = {".obj": b"# " + word + b"\n" + data, ".ply": data[:after_format] + b"comment " + word + b"\n"
             + data[after_format:], ".stl": data[:5] + b" " + word + data[5:]}[suffix]
    with pytest.raises(UnicodeDecodeError):
        latin.decode("utf-8")
    path = tmp_path / f"latin{suffix}"
    path.write_bytes(latin)
    loaded, reference = load_mesh_asset(path, "cup"), load_mesh_asset(clean, "cup")
    np.testing.assert_array_equal(loaded.vertices, reference.vertices)
    np.testing.assert_array_equal(loaded.faces, reference.faces)


def test_a_binary_stl_with_a_latin1_header_is_read_as_binary(tmp_path):
    cup = make_asset("cup", "test", 2)
    path = tmp_path / "cup.stl"
    data = trimesh.exchange.stl.export_stl(cup.mesh)
    path.write_bytes("mod\xe8le".encode("latin-1").ljust(80, b" ") + data[80:])
    np.testing.assert_allclose(load_mesh_asset(path, "cup").extents, cup.extents, atol=1e-6)
