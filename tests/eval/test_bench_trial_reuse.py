"""A grasp already tried in a scene is not simulated again, and the reused outcome is the one a
fresh trial gives."""
from eval.bench.config import BenchmarkConfig
from eval.bench.scene import SceneRunner
from tests.eval.conftest import SMALL, records_content

TWIN = "tests.eval.twin_estimators:OracleTwin"
SCENES = range(3)


def _records(estimators, count_trials=None):
    runner = SceneRunner(BenchmarkConfig(estimators=estimators, **SMALL))
    if count_trials is not None:
        trial = runner.env.trial
        runner.env.trial = lambda action: count_trials.append(1) or trial(action)
    try:
        return [r for i in SCENES for r in runner.run(i).records]
    finally:
        runner.close()


def test_identical_grasps_are_tried_once_with_the_outcome_of_a_fresh_trial():
    calls = []
    both = _records(("oracle", TWIN), calls)
    oracle = [r for r in both if r["estimator"] == "oracle"]
    twin = [r for r in both if r["estimator"] == "oracle_twin"]
    planned = [r for r in oracle if r["grasp"].get("reason") not in ("no_estimate", "no_grasp_planned")]
    assert planned, "the small run must try some grasps"
    assert len(calls) == len(planned)  # the twin's grasps, equal to the oracle's, were not simulated again
    assert [r["grasp"] for r in twin] == [r["grasp"] for r in oracle]
    assert records_content(twin) == records_content(_records((TWIN,)))  # reused = what a fresh trial gives
