"""RenderConfig validation, the env's `denoise` kwarg, and no emitter samples on dark lights."""
import numpy as np
import pytest

from envs.mitsuba_scene import SAMPLERS, MitsubaScene, RenderConfig
from envs.scene import AreaLight
from tests.envs.render_fixtures import small_rig, three_object_scene


@pytest.mark.parametrize("name,value", [("spp", 0), ("spp", -4), ("spp", 2.5), ("spp", True), ("ir_spp", 0),
                                        ("ir_spp", -1), ("width", 0), ("max_depth", 0)])
def test_bad_sample_counts_and_sizes_are_refused_with_the_argument_and_range(name, value):
    with pytest.raises(ValueError, match=rf"{name} must be an integer >= 1"):
        RenderConfig(**{name: value})


@pytest.mark.parametrize("value", ["yes", 1, 0, None])
def test_denoise_must_be_a_bool(value):
    with pytest.raises(ValueError, match=r"denoise must be a bool \(True or False\)"):
        RenderConfig(denoise=value)


def test_sampler_must_be_known():
    with pytest.raises(ValueError, match="sampler must be one of"):
        RenderConfig(sampler="sobol")
    with pytest.raises(ValueError, match="denoise_guides must be one of"):
        RenderConfig(denoise_guides="albedo")
    assert RenderConfig().sampler in SAMPLERS and RenderConfig(denoise=np.bool_(False)).denoise == False  # noqa: E712


def test_env_refuses_bad_denoise_and_spp_before_rendering():
    from envs.transparent_grasp_env import TransparentGraspEnv

    with pytest.raises(ValueError, match="denoise"):
        TransparentGraspEnv(image_size=(64, 48), denoise="no")
    with pytest.raises(ValueError, match="spp"):
        TransparentGraspEnv(image_size=(64, 48), spp=0)
    with pytest.raises(ValueError, match="denoise_quality must be one of"):
        TransparentGraspEnv(image_size=(64, 48), denoise_quality="medium")
    env = TransparentGraspEnv(image_size=(64, 48), depth_sensor="none", denoise_quality="fast")
    assert env.renderer.config.denoise_quality == "fast"
    env.close()


@pytest.fixture(scope="module")
def scene():
    return MitsubaScene(RenderConfig(width=32, height=24, spp=2, ir_spp=2, max_objects=4, max_lights=3))


def test_render_refuses_zero_spp_instead_of_crashing(scene):
    spec = three_object_scene(small_rig(32, 24))
    scene.load(spec)
    scene.set_lighting("rgb")
    with pytest.raises(ValueError, match="spp must be an integer >= 1"):
        scene.render(spec.rig.T_world_left, 0, 0)


def test_unused_and_dark_lights_get_no_emitter_samples(scene):
    from dataclasses import replace

    spec = three_object_scene(small_rig(32, 24))
    lit = spec.environment.lights[0]
    dark = AreaLight(lit.centre, lit.size, (0.0, 0.0, 0.0))
    spec = replace(spec, environment=replace(spec.environment, lights=(lit, dark)))
    scene.load(spec)
    p = scene.params
    weights = [float(p[f"light{k}.emitter.sampling_weight"]) for k in range(3)]
    assert weights == [1.0, 0.0, 0.0]  # lit, dark, unused
    scene.set_lighting("rgb")
    assert float(p["projector.sampling_weight"]) == 0.0
    scene.set_lighting("ir")
    assert [float(p[f"light{k}.emitter.sampling_weight"]) for k in range(3)] == weights
    old = MitsubaScene(RenderConfig(width=32, height=24, max_objects=4, max_lights=3, sample_dark_lights=True))
    old.load(spec)
    assert [float(old.params[f"light{k}.emitter.sampling_weight"]) for k in range(3)] == [1.0, 1.0, 1.0]
