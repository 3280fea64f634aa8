"""Cached scene renders give the records of a fresh benchmark run, and a second run renders nothing."""
import pytest

from eval.bench.config import BenchmarkConfig
from eval.benchmark import run
from eval.records import read_records
from studies.ablation import cached_scenes
from studies.ablation.cached_scenes import run_cached
from tests.eval.conftest import SMALL

CLOCKS = ("latency_s", "scene_latency_s", "network_s", "solver_s")


def records_content(records):
    """Records without their wall-clock fields (StereoPose also times its network and solver)."""
    return [{k: v for k, v in r.items() if k not in CLOCKS} for r in records]


@pytest.mark.slow  # a fresh benchmark run (a spawned worker) and two cached ones, about 13 s
def test_cached_and_fresh_evaluations_write_the_same_records(tmp_path, monkeypatch):
    monkeypatch.setenv("TGRASP_CACHE_DIR", str(tmp_path / "cache"))
    config = BenchmarkConfig(estimators=("oracle", "stereopose"), **{**SMALL, "image_size": (160, 120), "scenes": 2,
                                                                      "categories": ("mug",), "grasp": False,
                                                                      "qualitative": 0})
    fresh = read_records(run(config, tmp_path / "fresh", progress=False))
    rendered = []
    real = cached_scenes.CachedEnv.reset

    def counting_reset(self, seed):
        before = self.rendered
        out = real(self, seed)
        rendered.append(self.rendered - before)
        return out
    monkeypatch.setattr(cached_scenes.CachedEnv, "reset", counting_reset)
    first = read_records(run_cached(config, tmp_path / "first"))
    second = read_records(run_cached(config, tmp_path / "second"))
    assert rendered == [1, 1, 0, 0]  # the second run reads both scenes back
    assert len(fresh) > 0 and any(r["pred"] is not None for r in fresh if r["estimator"] == "stereopose")
    assert records_content(first) == records_content(fresh) == records_content(second)


def test_grasp_runs_are_refused(tmp_path):
    with pytest.raises(ValueError, match="grasp must be False"):
        run_cached(BenchmarkConfig(estimators=("oracle",), **SMALL), tmp_path)
