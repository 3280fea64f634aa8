"""Hostile plug-ins and hostile command lines: recorded misses or one-line errors, never a crash."""
import json
from pathlib import Path

import pytest

from eval.bench.config import BenchmarkConfig
from eval.benchmark import main, run
from eval.records import read_records
from tests.eval.conftest import CLI_SMALL, SMALL, records_content

HOSTILE = "tests.eval.failing_estimators:"


def _by_estimator(records):
    out = {}
    for r in records:
        out.setdefault(r["estimator"], []).append(r)
    return out


def test_bad_return_values_mutators_and_hangs_become_misses(tmp_path):
    names = ["NoneEstimator", "DictEstimator", "BrokenGenerator", "Mutator", "Sleeper", "DepthProbe"]
    config = BenchmarkConfig(estimators=tuple(HOSTILE + n for n in names), grasp=False, estimate_timeout_s=0.5,
                             **{**SMALL, "scenes": 2})
    by = _by_estimator(read_records(run(config, tmp_path / "hostile", progress=False)))
    assert all("returned None" in r["error"] for r in by["returns_none"])
    assert all("returned dict items, not PoseEstimate" in r["error"] for r in by["returns_dicts"])
    assert all("generator broke midway" in r["error"] for r in by["broken_generator"])
    assert all(r["error"] == "timed out after 0.5 s" for r in by["sleeper"])
    assert all(r["pred"] is None for name in ("returns_none", "returns_dicts", "broken_generator", "sleeper")
               for r in by[name])
    alone = BenchmarkConfig(estimators=(HOSTILE + "DepthProbe",), grasp=False, **{**SMALL, "scenes": 2})
    clean = read_records(run(alone, tmp_path / "alone", progress=False))
    assert by["depth_probe"] and all(r["pred"] is not None for r in clean)
    assert records_content(by["depth_probe"]) == records_content(clean)  # the mutator before it changed nothing it saw



def test_a_timeout_caught_by_the_estimator_is_still_a_timeout(tmp_path):
    """An estimator that swallows the time limit's interruption and returns valid estimates late
    gets a timeout miss for every object, not its estimates."""
    config = BenchmarkConfig(estimators=("oracle", HOSTILE + "Swallower"), grasp=False, estimate_timeout_s=0.5,
                             **{**SMALL, "scenes": 1})
    by = _by_estimator(read_records(run(config, tmp_path / "swallow", progress=False)))
    assert by["swallower"] and len(by["swallower"]) == len(by["oracle"])
    assert all(r["pred"] is None and r["error"] == "timed out after 0.5 s" for r in by["swallower"])
    assert all(r["scene_latency_s"] >= 1.5 for r in by["swallower"])
    assert all(r["pred"] is not None for r in by["oracle"])


def test_a_true_pose_under_the_wrong_category_scores_as_a_miss_and_a_false_positive(tmp_path):
    from eval.score import score

    config = BenchmarkConfig(estimators=("oracle", HOSTILE + "Mislabeller"), grasp=False, **{**SMALL, "scenes": 2})
    records = read_records(run(config, tmp_path / "labels", progress=False))
    by = _by_estimator(records)
    assert all(r["pred"]["category"] == r["category"] for r in by["oracle"])  # stored in every record
    assert all(r["pred"]["category"] != r["category"] for r in by["mislabeller"])
    splits = score(records, intervals=None).metrics["splits"]["all"]
    assert splits["oracle"]["3D50"] == 100.0
    assert splits["mislabeller"]["3D50"] == 0.0 and splits["mislabeller"]["n_gt"] == splits["oracle"]["n_gt"]

def _cli(out, *extra):
    return main([*CLI_SMALL, "--estimators", "oracle", "--out", str(out), *extra])


@pytest.mark.parametrize("options, message", [
    (["--spp", "0"], "spp"), (["--spp", "-1"], "spp"), (["--num-objects", "3", "1"], "lo <= hi"),
    (["--image-size", "0", "0"], "image_size"), (["--estimators", "oracle", "oracle_0mm_0deg"], "both named"),
    (["--estimators", "oracle", "oracle"], "more than once"),
])
def test_bad_options_are_one_line_errors_that_leave_out_usable(tmp_path, capsys, options, message):
    out = tmp_path / "run"
    assert main([*CLI_SMALL, "--estimators", "oracle", "--out", str(out), *options]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and message in err and "Traceback" not in err
    assert not (out / "config.json").exists()


def test_a_failed_start_does_not_trap_out_and_fewer_scenes_report_only_those(tmp_path, capsys):
    out = tmp_path / "run"
    broken = tmp_path / "broken_ckpt"
    broken.mkdir()
    for name in ("config.json", "train.json"):
        src = Path(__file__).resolve().parents[2] / "assets" / "checkpoints" / "stereopose_cpu" / name
        (broken / name).write_text(src.read_text())
    (broken / "model.pt").write_bytes(b"\x80\x02 not a checkpoint")
    assert main([*CLI_SMALL, "--estimators", "stereopose", "--estimator-arg", f"stereopose.checkpoint={broken}",
                 "--out", str(out), "--no-grasp"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "corrupt or truncated" in err and "Traceback" not in err
    assert _cli(out, "--no-grasp", "--scenes", "2") == 0
    two = json.loads((out / "metrics.json").read_text())["splits"]["all"]["oracle"]["n_gt"]
    assert _cli(out, "--no-grasp", "--scenes", "1") == 0
    one = json.loads((out / "metrics.json").read_text())["splits"]["all"]["oracle"]["n_gt"]
    first_scene = [r for r in read_records(out / "records.jsonl") if r["scene"] == "test-00000" and r["gt"]]
    assert one == len(first_scene) < two
    assert json.loads((out / "config.json").read_text())["scenes"] == 2
    capsys.readouterr()
    assert _cli(out, "--no-grasp", "--scenes", "1", "--seed", "1") == 2  # another configuration
    err = capsys.readouterr().err
    assert err.startswith("error:") and "another configuration" in err and "seed" in err


def test_unwritable_out_is_a_one_line_error(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("in the way")
    assert _cli(blocker / "run", "--no-grasp", "--scenes", "1") == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "Traceback" not in err


def test_clear_mode_guards_its_directory_and_survives_a_torn_line(tmp_path, capsys):
    out = tmp_path / "clear"
    options = ["--mode", "clear", "--scenes", "1", "--num-objects", "1", "1"]
    assert _cli(out, *options) == 0
    rows = (out / "clearing.jsonl").read_text()
    assert (out / "config.json").exists() and rows.count("\n") == 1
    assert _cli(out, *options, "--seed", "1") == 2
    assert "another configuration" in capsys.readouterr().err
    (out / "clearing.jsonl").write_text(rows + '{"scene": "test-00001", "estim')
    assert _cli(out, *options) == 0
    assert (out / "clearing.jsonl").read_text() == rows
