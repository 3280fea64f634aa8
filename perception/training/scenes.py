"""What a set of rendered training shards draws: the scene settings every data generator shares.

    @dataclass(frozen=True)
    class FrameConfig(SceneShardConfig):        # adds only its own storage fields
        out_width: int = 320

Scene i of a generator comes from Generator(seed, i) through `sampling()` (envs.scene_sampler).
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

from assets import CATEGORIES
from envs.mitsuba_scene import RenderConfig
from envs.scene_sampler import SceneSampling


@dataclass(frozen=True)
class SceneShardConfig:
    """The scenes and the render (sensor) view of a shard generator."""

    split: str = "train"
    """Instance split ("train" / "test")."""
    categories: tuple[str, ...] = CATEGORIES
    """Categories the scenes draw from."""
    seed: int = 0
    """Scene i comes from Generator(seed, i)."""
    width: int = 640
    """Render (sensor) width in pixels (the env's default)."""
    height: int = 480
    """Render height in pixels."""
    fx: float = 600.0
    """Focal length at the render width (px), as the env."""
    spp: int = RenderConfig.spp
    """RGB samples per pixel (the env's default, so networks train on the views they are run on)."""
    denoise: bool = RenderConfig.denoise
    """Denoise the RGB views as the env does (RenderConfig.denoise)."""
    num_objects: tuple[int, int] = (2, 5)
    """Inclusive range of objects per scene."""
    scenes_per_shard: int = 64
    """Scenes per shard file."""
    instances: int | None = None
    """Instances per category to draw from (default: all of the split)."""

    def sampling(self) -> SceneSampling:
        return SceneSampling(categories=tuple(self.categories), split=self.split, num_objects=self.num_objects,
                             instances=self.instances)

    def render_config(self, **fields) -> RenderConfig:
        """The RenderConfig the generator renders with (the env's defaults but for size, spp and
        denoising); `fields` adds others (e.g. max_objects)."""
        return RenderConfig(width=self.width, height=self.height, spp=self.spp, denoise=self.denoise, **fields)

    def record(self) -> dict:
        """Every field as JSON-ready values (the manifest's "generator")."""
        out = asdict(self)
        out["categories"] = list(self.categories)
        return out
