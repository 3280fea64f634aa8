"""Denoising of the RGB views (OIDN via pyoidn), its guides, and the renderer's use of it."""
import numpy as np
import pytest

from envs.denoise import Denoiser
from envs.mitsuba_scene import RenderConfig
from envs.renderer import StereoRenderer
from tests.envs.render_fixtures import small_rig, three_object_scene

W, H = 96, 72


@pytest.fixture(scope="module")
def renderer():
    return StereoRenderer(RenderConfig(width=W, height=H, spp=4, ir_spp=2, max_objects=4), sensor="none")


@pytest.fixture(scope="module")
def scene(renderer):
    spec = three_object_scene(small_rig(W, H), seed=3)
    renderer.scene.load(spec)
    renderer.scene.set_lighting("rgb")
    return spec


@pytest.fixture(scope="module")
def reference(renderer, scene):
    return np.mean([renderer.scene.render(scene.rig.T_world_left, 64, 100 + k) for k in range(4)], axis=0)


def _rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


@pytest.mark.parametrize("guides", ["none", "first_hit", "through_glass"])
def test_denoising_brings_a_noisy_view_closer_to_a_converged_one(renderer, scene, reference, guides):
    T = scene.rig.T_world_left
    raw = renderer.scene.render(T, 4, 1)
    if guides != "none":
        raw = np.concatenate([raw, renderer.scene.render_guides(T, 1, kind=guides)], axis=2)
    clean = renderer.finish_rgb(raw)
    assert clean.shape == (H, W, 3) and clean.dtype == np.float32
    assert _rmse(clean, reference) < 0.7 * _rmse(raw[..., :3], reference)


def test_denoiser_is_deterministic_and_thread_count_independent_on_cpu(renderer, scene):
    color = renderer.scene.render(scene.rig.T_world_left, 4, 1)
    guides = renderer.scene.render_guides(scene.rig.T_world_left, 1, kind="first_hit")
    albedo, normal = guides[..., :3], guides[..., 3:]
    first = renderer.denoiser(color, albedo, normal)
    assert np.array_equal(first, renderer.denoiser(color, albedo, normal))
    one_thread = Denoiser("cpu", threads=1)
    try:
        assert np.array_equal(first, one_thread(color, albedo, normal))
    finally:
        one_thread.close()


def _eroded(mask):
    return mask & np.roll(mask, 1, 0) & np.roll(mask, -1, 0) & np.roll(mask, 1, 1) & np.roll(mask, -1, 1)


def test_guides_are_albedo_and_unit_normals_and_only_through_glass_ones_see_past_the_glass(renderer, scene):
    T = scene.rig.T_world_left
    first = renderer.scene.render_guides(T, 0, kind="first_hit")
    through = renderer.scene.render_guides(T, 0, kind="through_glass")
    assert first.shape == through.shape == (H, W, 6)
    truth = renderer.render(scene, nocs_maps=False).left
    glass = _eroded(truth.instance_mask > 0)
    table = _eroded((truth.instance_mask == 0) & (truth.depth > 0))
    for guides in (first, through):
        albedo, normal = guides[..., :3], guides[..., 3:]
        assert albedo.min() >= 0 and albedo.max() <= 1
        assert np.all(albedo[table].max(axis=1) > 0)
        assert np.median(np.linalg.norm(normal[glass], axis=1)) == pytest.approx(1.0, abs=0.02)
    assert glass.sum() > 50 and np.all(first[glass, :3] == 0)  # the dielectric has no diffuse lobe
    assert np.mean(through[glass, :3].max(axis=1) > 0) > 0.9  # the table behind (or mirrored in) it
    assert np.median(np.abs(through[table, :3] - first[table, :3])) < 1e-3  # same surface off the glass
    assert np.array_equal(through[..., 3:], first[..., 3:])  # both: the first hit's normal


def test_denoise_flag_changes_only_the_rgb_views():
    spec = three_object_scene(small_rig(W, H), seed=4)
    raw = StereoRenderer(RenderConfig(width=W, height=H, spp=4, ir_spp=2, max_objects=4, denoise=False))
    clean = StereoRenderer(RenderConfig(width=W, height=H, spp=4, ir_spp=2, max_objects=4, denoise=True))
    a, b = raw.render(spec), clean.render(spec)
    assert raw.denoiser is None and "denoise" in b.timings and "denoise" not in a.timings
    assert not np.array_equal(a.left_rgb, b.left_rgb)
    assert np.array_equal(a.ir_left, b.ir_left) and np.array_equal(a.depth, b.depth)
    assert np.array_equal(b.left_rgb, clean.render(spec).left_rgb)  # same seed, same pixels


def test_bad_denoiser_input_is_refused(renderer):
    d = renderer.denoiser
    img = np.ones((8, 8, 3), np.float32)
    with pytest.raises(ValueError, match="both albedo and normal"):
        d(img, albedo=img)
    with pytest.raises(ValueError, match="albedo must be"):
        d(img, np.ones((8, 9, 3), np.float32), img)
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        d(np.ones((8, 8), np.float32))
    with pytest.raises(ValueError, match="device"):
        Denoiser("tpu")
