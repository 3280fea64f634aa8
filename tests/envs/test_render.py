import numpy as np
import pytest

from envs.camera import project
from envs.gt_maps import MISS
from envs.mitsuba_scene import RenderConfig
from envs.renderer import StereoRenderer
from tests.envs.render_fixtures import small_rig, standing, three_object_scene

W, H = 96, 72


@pytest.fixture(scope="module")
def renderer():
    return StereoRenderer(RenderConfig(width=W, height=H, spp=4, ir_spp=2, max_objects=4), sensor="active_stereo")


@pytest.fixture(scope="module")
def scene():
    return three_object_scene(small_rig(W, H), seed=5)


@pytest.fixture(scope="module")
def output(renderer, scene):
    return renderer.render(scene)


def _object_points(view, obj, k):
    vv, uu = np.nonzero(view.instance_mask == k + 1)
    return vv, uu, view.front_nocs[vv, uu], view.back_nocs[vv, uu]


def test_front_nocs_reprojects_onto_its_pixel(output, scene):
    rig = scene.rig
    for view, T_wc in ((output.left, rig.T_world_left), (output.right, rig.T_world_right)):
        errors = []
        for k, obj in enumerate(scene.objects):
            vv, uu, front, _ = _object_points(view, obj, k)
            assert len(vv) > 20
            world = ((front - 0.5) * obj.asset.nocs_scale) @ obj.T_world_object[:3, :3].T + obj.T_world_object[:3, 3]
            uv = project(rig.intrinsics.K, np.linalg.inv(T_wc), world)
            errors.append(np.linalg.norm(uv - np.stack([uu, vv], 1), axis=1))
        assert np.median(np.concatenate(errors)) < 0.5


def _hit_count(renderer, scene, k, pixels):
    """Number of intersections of each left pixel ray with object k (occluders passed through)."""
    from envs.camera import pixel_rays

    eye, dirs, _ = pixel_rays(scene.rig.intrinsics, scene.rig.T_world_left)
    origins = np.broadcast_to(eye, (len(pixels), 3)).copy()
    d = dirs[pixels]
    count = np.zeros(len(pixels), int)
    active = np.arange(len(pixels))
    for _ in range(40):
        found, dist, points, _ = renderer.caster.cast_until(origins[active], d[active], lambda i: i == k)
        hit = found == k
        count[active[hit]] += 1
        origins[active[hit]] = points[hit] + 2e-5 * d[active[hit]]
        active = active[hit]
        if not len(active):
            break
    return count


def test_back_map_is_the_far_side_and_differs_where_the_ray_crosses_more_walls(renderer, scene, output):
    view = output.left
    for k, obj in enumerate(scene.objects):
        vv, uu, front, back = _object_points(view, obj, k)
        assert np.all(back > 0)
        gap = np.linalg.norm(front - back, axis=1) * obj.asset.nocs_scale
        hits = _hit_count(renderer, scene, k, vv * W + uu)
        # Closed solid: every entry has an exit (grazing rays at the silhouette may count one).
        assert np.mean(hits % 2 == 0) > 0.9
        one_pair, more = hits == 2, hits >= 4
        assert more.sum() > 10
        # One surface pair: front and back are entry and exit of one wall (or a solid part).
        if one_pair.any():
            assert np.median(gap[one_pair]) < 0.02
        assert np.median(gap[more]) > 0.02
        assert np.median(gap[more]) > 3 * np.median(gap[one_pair]) if one_pair.sum() > 5 else True


def test_mask_depth_and_nocs_agree(scene, output):
    rig = scene.rig
    view = output.left
    T_cw = np.linalg.inv(rig.T_world_left)
    outside = view.instance_mask == 0
    assert np.all(view.front_nocs[outside] == 0) and np.all(view.back_nocs[outside] == 0)
    for k, obj in enumerate(scene.objects):
        vv, uu, front, _ = _object_points(view, obj, k)
        assert front.min() >= -1e-6 and front.max() <= 1 + 1e-6
        world = ((front - 0.5) * obj.asset.nocs_scale) @ obj.T_world_object[:3, :3].T + obj.T_world_object[:3, 3]
        z = world @ T_cw[:3, :3].T[:, 2] + T_cw[2, 3]
        np.testing.assert_allclose(view.depth[vv, uu], z, atol=1e-4)
    assert np.all(view.depth > 0)  # the table and backdrop fill the frame
    assert np.all(view.background_depth[~outside] > view.depth[~outside])


def test_visibility_and_handle(scene, output):
    for truth in output.left.objects:
        assert 0 < truth.visible_fraction <= 1
    assert output.left.objects[2].handle_visible  # the mug, whole in view
    assert not output.left.objects[0].handle_visible and not output.left.objects[1].handle_visible


def _handle_outside_position(rig):
    """An x position on the table where the mug's body is in view and its whole handle is not."""
    for x in np.arange(0.15, 0.45, 0.005):
        mug = standing("mug", 2, float(x), 0.0, 0.0)  # yaw 0: the handle points along world +x
        world = mug.world_vertices()
        u = project(rig.intrinsics.K, np.linalg.inv(rig.T_world_left), world)[:, 0]
        handle = np.zeros(len(world), bool)
        handle[mug.asset.faces[mug.asset.part_labels == 1].ravel()] = True
        if u[handle].min() > W + 1 and (u[~handle] < W - 3).sum() > 50:
            return mug
    raise AssertionError("no such position")


def test_mug_with_its_handle_out_of_frame_has_no_visible_handle(renderer):
    from envs.scene import SceneSpec

    rig = small_rig(W, H)
    env = three_object_scene(rig).environment
    mug = _handle_outside_position(rig)
    truth = renderer.render(SceneSpec((mug,), rig, env, seed=1)).left.objects[0]
    assert truth.pixels > 0 and not truth.handle_visible
    turned = standing("mug", 2, float(mug.T_world_object[0, 3]) - 0.05, 0.0, np.pi)
    assert renderer.render(SceneSpec((turned,), rig, env, seed=1)).left.objects[0].handle_visible


def test_same_seed_gives_identical_images(renderer, scene, output):
    again = renderer.render(scene)
    assert np.array_equal(again.left_rgb, output.left_rgb)
    assert np.array_equal(again.right_rgb, output.right_rgb)
    assert np.array_equal(again.ir_left, output.ir_left)
    assert np.array_equal(again.depth, output.depth)
    from dataclasses import replace

    other = renderer.render(replace(scene, seed=scene.seed + 1))
    assert not np.array_equal(other.left_rgb, output.left_rgb)


def test_right_view_is_the_left_shifted_by_the_baseline(scene, output):
    ys_l = np.nonzero(output.left.instance_mask == 2)
    ys_r = np.nonzero(output.right.instance_mask == 2)
    # Same rows (rectified), objects move left in the right image.
    assert abs(np.median(ys_l[0]) - np.median(ys_r[0])) <= 1
    assert np.median(ys_r[1]) < np.median(ys_l[1])


def test_output_types(output):
    assert output.left_rgb.shape == (H, W, 3) and output.left_rgb.dtype == np.uint8
    assert output.depth.shape == (H, W) and output.depth.dtype == np.float32
    assert output.ir_left.dtype == np.uint8 and output.ir_left.shape == (H, W)
    assert output.left.instance_mask.dtype == np.uint8
    assert MISS == -1


def test_window_renders_the_same_pixels_as_the_full_frame_and_ignores_history(renderer, scene):
    ms = renderer.scene
    ms.load(scene)
    ms.set_lighting("rgb")
    window = (30, 20, 40, 30)
    T = scene.rig.T_world_left
    first = ms.render(T, 2, 7, window)
    ms.render(T, 2, 7, (5, 5, 16, 16))
    assert np.array_equal(ms.render(T, 2, 7, window), first)  # no dependence on the previous window
    full = ms.render(T, 64, 1)
    part = ms.render(T, 64, 1, window)
    x0, y0, w, h = window
    same = np.abs(part - full[y0:y0 + h, x0:x0 + w]).mean()
    shifted = np.abs(part - full[y0 + 2:y0 + h + 2, x0 + 3:x0 + w + 3]).mean()
    assert same < 0.5 * shifted
    with pytest.raises(ValueError, match="window"):
        ms.render(T, 2, 0, (90, 0, 20, 10))


def test_amodal_and_back_maps_equal_the_per_object_ray_following(renderer, scene, output):
    """The joint loops of view_truth give what following each object's rays alone gives."""
    from envs.camera import pixel_rays
    from envs.gt_maps import box_pixels

    eye, dirs, _ = pixel_rays(scene.rig.intrinsics, scene.rig.T_world_left)
    T_cw = np.linalg.inv(scene.rig.T_world_left)
    for k, obj in enumerate(scene.objects):
        box = box_pixels(obj, scene.rig.intrinsics, scene.rig.T_world_left, T_cw)
        found, _, _, _ = renderer.caster.cast_until(eye, dirs[box], lambda i, k=k: i == k)
        assert output.left.objects[k].amodal_pixels == int((found == k).sum()) > 0
        pix = np.flatnonzero(output.left.instance_mask.ravel() == k + 1)
        _, t, _, _ = renderer.caster.cast(eye, dirs[pix])
        start = eye + dirs[pix] * (t + obj.asset.nocs_scale + 0.01)[:, None]
        found, _, p_back, _ = renderer.caster.cast_until(start, -dirs[pix], lambda i, k=k: i == k)
        T_ow = np.linalg.inv(obj.T_world_object)
        expected = obj.asset.to_nocs(p_back @ T_ow[:3, :3].T + T_ow[:3, 3]).astype(np.float32)
        ok = found == k
        assert ok.mean() > 0.9
        np.testing.assert_array_equal(output.left.back_nocs.reshape(-1, 3)[pix[ok]], expected[ok])


@pytest.mark.slow
def test_ir_pair_at_half_size_is_the_sensor_of_a_half_size_rig_enlarged(scene):
    from dataclasses import replace

    from envs.camera import Intrinsics

    config = RenderConfig(width=W, height=H, spp=1, ir_spp=2, max_objects=4, denoise=False)
    out = StereoRenderer(replace(config, ir_scale=2)).render(scene)
    assert out.ir_left.shape == out.ir_right.shape == (H // 2, W // 2) and out.depth.shape == (H, W)
    intr = scene.rig.intrinsics
    half_rig = replace(scene.rig, intrinsics=Intrinsics(W // 2, H // 2, intr.fx / 2))
    half_depth, _ = StereoRenderer(replace(config, width=W // 2, height=H // 2)).render_sensor_only(
        replace(scene, rig=half_rig))
    assert (half_depth > 0).any()
    np.testing.assert_array_equal(out.depth, np.repeat(np.repeat(half_depth, 2, axis=0), 2, axis=1))
    with pytest.raises(ValueError, match="ir_scale 5 must divide"):
        RenderConfig(width=W, height=H, ir_scale=5)
