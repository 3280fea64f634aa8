"""config.json states the machine (CPU, library versions, render backend); a resume on another
machine goes on with a warning and lists both environments."""
import json
from importlib.metadata import version

import pytest

from eval.bench.config import BenchmarkConfig
from eval.bench.environment import cpu_model, differences, environment_fields, library_versions, run_environment
from eval.benchmark import run
from eval.records import read_records
from tests.eval.conftest import SMALL, records_content


def test_cpu_model_reads_cpuinfo(tmp_path):
    info = tmp_path / "cpuinfo"
    info.write_text("processor\t: 0\nvendor_id\t: GenuineIntel\nmodel name\t: Example CPU @ 2.00GHz\n")
    assert cpu_model(info) == "Example CPU @ 2.00GHz"
    assert cpu_model(tmp_path / "missing")  # falls back to what platform knows


def test_library_versions_name_the_installed_ones():
    versions = library_versions(("numpy", "no-such-distribution-xyz"))
    assert versions == {"numpy": version("numpy"), "no-such-distribution-xyz": "not installed"}


def test_the_run_environment_names_the_backend_and_the_libraries():
    env = run_environment()
    assert env["cpu"] == cpu_model() and env["cpus"] >= 1
    assert env["render_backend"] in ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
    assert env["libraries"]["torch"] == version("torch")


def test_environment_fields_keep_the_first_and_append_a_changed_one():
    first = {"cpu": "A", "libraries": {"numpy": "1"}, "render_backend": "llvm_ad_rgb"}
    fields, changed = environment_fields(None, first, 0)
    assert fields == {"environment": first} and changed == []
    same, changed = environment_fields({"scenes": 3, **fields}, dict(first), 3)
    assert same == fields and changed == []
    other = {**first, "cpu": "B", "libraries": {"numpy": "2"}}
    moved, changed = environment_fields({"scenes": 3, **fields}, other, 3)
    assert changed == ["cpu", "libraries.numpy"]
    assert moved["environment"] == first
    assert moved["resumed_environments"] == [{"environment": other, "scenes_done_before": 3}]
    assert differences(other, moved["resumed_environments"][-1]["environment"]) == []


@pytest.mark.slow  # three small benchmark runs: about 25 s on 2 busy cores
def test_config_json_states_the_machine_and_a_resume_elsewhere_goes_on_with_a_warning(tmp_path, capsys):
    config = BenchmarkConfig(estimators=("oracle",), grasp=False, **{**SMALL, "scenes": 1})
    run(config, tmp_path, progress=False)
    stored = json.loads((tmp_path / "config.json").read_text())
    env = stored["environment"]
    assert env["cpu"] == cpu_model() and env["libraries"]["numpy"] == version("numpy")
    assert set(env["libraries"]) == {"numpy", "torch", "mitsuba", "drjit", "pybullet", "pyoidn",
                                     "opencv-python-headless"}
    assert env["render_backend"] in ("cuda_ad_rgb", "llvm_ad_rgb", "scalar_rgb")
    assert BenchmarkConfig.from_json((tmp_path / "config.json").read_text()) == config
    first = read_records(tmp_path / "records.jsonl")

    stored["environment"] = {**env, "cpu": "Another CPU", "libraries": {**env["libraries"], "numpy": "0.0"}}
    (tmp_path / "config.json").write_text(json.dumps(stored))  # as if made on another machine
    capsys.readouterr()
    run(BenchmarkConfig(estimators=("oracle",), grasp=False, **{**SMALL, "scenes": 2}), tmp_path, progress=False)
    err = capsys.readouterr().err
    assert "warning:" in err and "cpu, libraries.numpy" in err and "§Reproducibility" in err
    resumed = json.loads((tmp_path / "config.json").read_text())
    assert resumed["environment"]["cpu"] == "Another CPU"
    assert resumed["resumed_environments"] == [{"environment": env, "scenes_done_before": 1}]
    records = read_records(tmp_path / "records.jsonl")
    assert records_content(records[:len(first)]) == records_content(first)
    assert len({r["scene"] for r in records}) == 2
    capsys.readouterr()
    run(BenchmarkConfig(estimators=("oracle",), grasp=False, **{**SMALL, "scenes": 2}), tmp_path, progress=False)
    assert "warning:" not in capsys.readouterr().err  # compared with the last environment: this one
