"""Kernel-input plugins (envs.kernel_inputs): Mitsuba's pixels, and one kernel for every scene."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from envs.mitsuba_scene import MitsubaScene, RenderConfig
from envs.scene import AreaLight, GlassMaterial
from tests.envs.render_fixtures import small_rig, three_object_scene

mi = pytest.importorskip("mitsuba")
dr = pytest.importorskip("drjit")


@pytest.fixture(scope="module")
def renderer():
    scene = MitsubaScene(RenderConfig(width=96, height=72, spp=4, denoise=False))
    if scene.backend.name == "scalar":
        pytest.skip("the scalar backend has no kernels and uses Mitsuba's own plugins")
    return scene


def _sphere_scene(glass: dict, table_texture: dict) -> object:
    return mi.load_dict({
        "type": "scene", "integrator": {"type": "path", "max_depth": 12},
        "sphere": {"type": "sphere", "radius": 0.5, "bsdf": glass},
        "table": {"type": "rectangle", "to_world": mi.ScalarTransform4f().translate([0, 0, -0.6]).scale([2, 2, 1]),
                  "bsdf": {"type": "diffuse", "reflectance": table_texture}},
        "light": {"type": "constant"},
        "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 48, "height": 36},
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, -3, 2], target=[0, 0, 0], up=[0, 0, 1])}})


@pytest.mark.parametrize("eta, uv_scale", [(1.5, 2.0), (1.46, 0.9)])
def test_plugins_render_mitsubas_dielectric_and_bitmap_to_float_precision(renderer, eta, uv_scale):
    texture = np.random.default_rng(0).random((32, 32, 3)).astype(np.float32)
    tint = {"type": "rgb", "value": [0.9, 1.0, 0.8]}
    ours = _sphere_scene({"type": "tg_dielectric", "eta": eta, "specular_transmittance": tint},
                         {"type": "tg_uv_scaled", "scale": uv_scale,
                          "texture": {"type": "bitmap", "bitmap": mi.Bitmap(texture)}})
    theirs = _sphere_scene({"type": "dielectric", "int_ior": eta, "ext_ior": 1.0, "specular_transmittance": tint},
                           {"type": "bitmap", "bitmap": mi.Bitmap(texture),
                            "to_uv": mi.ScalarTransform3f().scale([uv_scale, uv_scale])})
    a = np.asarray(mi.render(ours, spp=4, seed=1))
    b = np.asarray(mi.render(theirs, spp=4, seed=1))
    assert a.mean() > 0.05
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-5)


def _kernel_hashes(renderer: MitsubaScene, spec) -> set[int]:
    dr.kernel_history_clear()
    renderer.load(spec)
    renderer.set_lighting("rgb")
    renderer.render(spec.rig.T_world_left, 2, seed=0)
    renderer.set_lighting("ir")
    renderer.render(spec.rig.T_world_left, 2, seed=0)
    return {k["hash"] for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT}


def _another_scene(spec):
    """`spec` with other IORs, tints, table UV scale, light poses and backdrop distance."""
    objects = tuple(dataclasses.replace(o, material=GlassMaterial(ior=1.45 + 0.03 * k, tint=(0.9, 1.0, 0.95)))
                    for k, o in enumerate(spec.objects))
    env = spec.environment
    lights = tuple(AreaLight(centre=tuple(np.asarray(light.centre) + (0.3, -0.2, 0.1)), size=light.size * 1.3,
                              radiance=light.radiance) for light in env.lights)
    env = dataclasses.replace(env, table_uv_scale=env.table_uv_scale * 1.7 + 0.1, lights=lights,
                              backdrop_distance=env.backdrop_distance + 0.4)
    return dataclasses.replace(spec, objects=objects, environment=env)


def test_a_new_scene_reuses_the_path_tracing_kernels(renderer):
    flag = dr.flag(dr.JitFlag.KernelHistory)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        spec = three_object_scene(small_rig(96, 72), seed=3)
        first = _kernel_hashes(renderer, spec)
        other = _another_scene(spec)
        second = _kernel_hashes(renderer, other)
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, flag)
    assert first and second <= first, f"{len(second - first)} kernel(s) compiled for the new scene's values"
    p = renderer.params  # and the new values reached the plugins
    assert dr.allclose(p["obj1.bsdf.eta"], other.objects[1].material.ior)
    assert dr.allclose(p["table.bsdf.reflectance.scale"], 1.5 * other.environment.table_uv_scale)
