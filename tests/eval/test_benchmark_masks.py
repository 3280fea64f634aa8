"""The benchmark's mask source: `--masks learned` end to end, named in config.json and every
record, and a run of one source never resumed with the other."""
import json

import numpy as np
import pytest

from eval.bench.config import BenchmarkConfig
from eval.bench.store import RecordStore
from eval.benchmark import main, run
from eval.records import read_records
from tests.eval.conftest import CLI_SMALL, SMALL

LEARNED = {**SMALL, "image_size": (320, 240), "num_objects": (2, 3), "scenes": 1}


def test_a_learned_run_matches_detections_to_objects(tmp_path):
    records = read_records(run(BenchmarkConfig(estimators=("oracle",), masks="learned", **LEARNED), tmp_path,
                               progress=False))
    assert json.loads((tmp_path / "config.json").read_text())["masks"] == "learned"
    assert records and all(r["masks"] == "learned" for r in records)
    objects = [r for r in records if r["gt"] is not None]
    for r in objects:
        if r["detection"] is None:
            assert r["pred"] is None and r["error"] == "not_detected"
            assert r["grasp"] == {"success": False, "reason": "not_detected"}
        else:
            assert r["detection"]["iou"] >= 0.5 and r["pred"] is not None
    exact = [r for r in objects if r["pred"] is not None and r["pred"]["category"] == r["category"]]
    assert exact, "the segmenter found none of the objects"
    for r in exact:  # the oracle answers for the object its detection matched, under that detection's slot
        assert np.allclose(r["pred"]["t"], r["gt"]["t"]) and np.allclose(r["pred"]["R"], r["gt"]["R"])


def stored_run(out, masks: str) -> None:
    store = RecordStore(out, BenchmarkConfig(estimators=("oracle",), masks=masks, **SMALL))
    store.add("test-00000", [])
    store.close()


@pytest.mark.parametrize("stored, asked", [("gt", "learned"), ("learned", "gt")])
def test_a_run_of_the_other_mask_source_is_refused(tmp_path, stored, asked, capsys):
    stored_run(tmp_path, stored)
    with pytest.raises(ValueError, match=f"masks={stored!r} and this run asks for masks={asked!r}"):
        RecordStore(tmp_path, BenchmarkConfig(estimators=("oracle",), masks=asked, **SMALL))
    assert main(["--estimators", "oracle", "--masks", asked, *CLI_SMALL, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("error: ") and f"--masks {stored} to resume it" in err[-1]
    assert (tmp_path / "done.txt").read_text() == "test-00000\n"     # nothing of the stored run is lost


def test_a_run_made_before_the_mask_source_was_recorded_resumes_as_gt(tmp_path):
    stored_run(tmp_path, "gt")
    raw = json.loads((tmp_path / "config.json").read_text())
    del raw["masks"]
    (tmp_path / "config.json").write_text(json.dumps(raw))
    RecordStore(tmp_path, BenchmarkConfig(estimators=("oracle",), **SMALL)).close()
    with pytest.raises(ValueError, match="masks='gt'"):
        RecordStore(tmp_path, BenchmarkConfig(estimators=("oracle",), masks="learned", **SMALL))


def test_bad_mask_options_are_named(tmp_path, capsys):
    with pytest.raises(ValueError, match="masks must be one of"):
        BenchmarkConfig(masks="segmenter")
    with pytest.raises(ValueError, match="--dataset takes --masks gt"):
        BenchmarkConfig(dataset="tod:data", grasp=False, masks="learned")
    with pytest.raises(SystemExit):
        main(["--masks", "segmenter", "--out", str(tmp_path)])
    assert "--masks" in capsys.readouterr().err


def test_the_env_is_asked_for_learned_masks_only_when_they_are_wanted():
    assert "masks" not in BenchmarkConfig().env_kwargs(ground_truth_maps=False)
    assert BenchmarkConfig(masks="learned").env_kwargs(ground_truth_maps=False)["masks"] == "learned"
