"""What a GPU run renders, trains and evaluates: the full plan for a CUDA machine and the toy one.

Standard library only. The plan is written to OUT/plan.json and every stage reads it from there,
so the stage processes and the record of the run agree.
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

CATEGORIES = ("bottle", "cup", "mug")
EVAL_SPLITS = ("bottle", "bottle_cup", "mug")


@dataclass(frozen=True)
class RunPlan:
    """Every setting of one run (the budget's deadlines come separately)."""

    toy: bool
    out: str
    """OUT_DIR: what is returned (checkpoint, figures, summary)."""
    work: str
    """Scratch directory: shards, the fp32 training directory (not returned)."""
    device: str = "cuda"
    """torch device of training and evaluation."""
    render_backend: str = "cuda"
    """Mitsuba backend asked for ("cuda"; "auto" picks cuda, llvm or scalar); a failing cuda falls back to auto."""
    datagen_workers: int = 14
    """Rendering processes (each a PyBullet world and a Mitsuba scene)."""
    loader_workers: int = 12
    """DataLoader worker processes of training."""
    categories: tuple[str, ...] = CATEGORIES
    image_size: tuple[int, int] = (640, 480)
    fx: float = 600.0
    datagen_spp: int | None = None
    """RGB spp of the shards (None: the data generator's default; denoising as the renderer's default)."""
    crop_size: int = 224
    """Side of the stored crops: the paper's network input, so no resampling."""
    min_pixels: int = 150
    num_objects: tuple[int, int] = (2, 5)
    scenes_per_shard: int = 16
    instances: int | None = None
    """Instances per category (None: all of the split)."""
    test_scenes: int = 40
    train_scenes: int | None = None
    """None: render until the stage's deadline (finished shards are kept)."""
    configs: tuple[str, ...] = ("paper", "cpu")
    """StereoPose presets to try in order; the first whose training step fits in memory trains."""
    overrides: tuple[str, ...] = ("train.checkpoint_every=250", "train.log_every=20", "data.shards_in_memory=4")
    max_steps: int | None = None
    """Cap on the optimisation steps (None: as many as the budget allows)."""
    bench_repeats: int = 5
    """Timed training steps of the step benchmark (after `bench_warmup` untimed ones)."""
    bench_warmup: int = 3
    torch_threads: int | None = None
    """torch CPU threads of the stages (None: torch's default)."""
    val_passes: int = 4
    """Validation passes over the training run (on the test shards, 4 batches each)."""
    step_safety: float = 0.85
    """Planned steps = safety x training seconds / benchmarked step time."""
    train_margin_s: float = 20.0
    """Training stops this long before its deadline (last checkpoint, loss curve)."""
    render_observations: int = 3
    """Observations timed after one warm-up (full frames: RGB pair, IR pair + matching, GT maps)."""
    render_spp: int | None = None
    """RGB spp of the timed observations (None: the renderer's default)."""
    eval_splits: tuple[str, ...] = EVAL_SPLITS
    eval_objects: int = 20
    """Test objects per split of the pose evaluation (scenes in order, fixed seed)."""
    eval_workers: int = 4
    eval_spp: int | None = None
    eval_min_pixels: int = 100
    nocs_samples: int | None = None
    """Test crops of the NOCS evaluation (None: all)."""
    seed: int = 0
    test_seed: int = 1
    notes: tuple[str, ...] = field(default_factory=tuple)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1)

    @classmethod
    def from_json(cls, text: str) -> "RunPlan":
        raw = json.loads(text)
        for key in ("categories", "image_size", "num_objects", "configs", "overrides", "eval_splits", "notes"):
            raw[key] = tuple(raw[key])
        return cls(**raw)

    def path(self, *parts: str) -> Path:
        """A path under the work directory."""
        return Path(self.work).joinpath(*parts)

    def out_path(self, *parts: str) -> Path:
        """A path under OUT_DIR."""
        return Path(self.out).joinpath(*parts)


def full_plan(out: str, work: str, cores: int, datagen_workers: int | None = None) -> RunPlan:
    """The CUDA run: paper config, 640x480 frames, 224 px crops, all cores busy."""
    workers = datagen_workers or max(1, cores - 2)
    return RunPlan(toy=False, out=out, work=work, datagen_workers=workers, loader_workers=max(1, min(12, cores - 4)),
                   eval_workers=max(1, min(4, cores // 4)))


TOY_MODEL = ("model.crop_size=32", "model.backbone_width=8", "model.backbone_stride=8", "model.psp_channels=32",
             "model.decoder_channels=[16,16]", "model.feature_stride=4", "model.feature_channels=16",
             "model.attention_channels=8", "model.n_prior_points=64", "model.n_sample_points=64",
             "model.local_dim=16", "model.global_dim=32", "model.head_hidden=[32,32]",
             "train.batch_size=4", "train.log_every=1", "train.checkpoint_every=100")
"""A seconds-fast network on 32 px crops (the training tests' tiny config)."""


def toy_plan(out: str, work: str) -> RunPlan:
    """The CPU rehearsal: every stage, a few bottle scenes at 160x120, a few steps, one object per split."""
    return RunPlan(toy=True, out=out, work=work, device="cpu", render_backend="auto", datagen_workers=1,
                   loader_workers=0, categories=("bottle",), image_size=(160, 120), fx=150.0, datagen_spp=2,
                   crop_size=32, min_pixels=40, num_objects=(2, 3), scenes_per_shard=2, instances=1, test_scenes=2,
                   train_scenes=3, configs=("cpu",), overrides=TOY_MODEL, max_steps=3, train_margin_s=5.0,
                   bench_repeats=2, bench_warmup=1, torch_threads=1, val_passes=1,
                   render_observations=1, render_spp=2, eval_splits=("bottle",), eval_objects=1, eval_workers=1,
                   eval_spp=2, eval_min_pixels=30, nocs_samples=8)
