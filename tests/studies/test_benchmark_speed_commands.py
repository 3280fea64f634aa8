"""The speed commands: bad options refused before timing anything; the bench breakdown's sums and shares."""
from studies.speed import backends_speed, bench_breakdown, cold_start


def test_backends_speed_refuses_a_bad_scene_count(tmp_path, capsys):
    assert backends_speed.main(["--scenes", "0", "--out", str(tmp_path / "s.json")]) == 2
    assert capsys.readouterr().err.startswith("error: ") and not (tmp_path / "s.json").exists()


def test_cold_start_refuses_a_bad_scene_count(tmp_path, capsys):
    assert cold_start.main(["--scenes", "0", "--out", str(tmp_path / "c.json")]) == 2
    assert capsys.readouterr().err.startswith("error: ") and not (tmp_path / "c.json").exists()


def test_record_contents_ignore_wall_clock_fields():
    a = [{"scene": "s", "latency_s": 1.0, "network_s": 0.2, "pred": None}]
    b = [{"scene": "s", "latency_s": 3.0, "network_s": 0.1, "pred": None}]
    assert backends_speed.content(a) == backends_speed.content(b)
    assert backends_speed.content(a) != backends_speed.content([{"scene": "t", "latency_s": 1.0, "pred": None}])


def test_bench_breakdown_timer_adds_every_call_and_passes_results_through():
    clock = {"f": 0.5}
    f = bench_breakdown.timed(clock, "f", lambda x, y=1: x + y)
    assert f(2, y=3) == 5 and f(1) == 2
    assert 0.5 < clock["f"] < 1.0


def test_bench_breakdown_shares_and_projection():
    rows = [{"scene": "a", "objects": 2, "total_s": 10.0, "reset": 6.0, "grasp_trials": 3.0, "other_s": 1.0,
             "reset:rgb_left": 1.0},
            {"scene": "b", "objects": 3, "total_s": 20.0, "reset": 8.0, "grasp_trials": 10.0, "other_s": 2.0,
             "reset:rgb_left": 2.0}]
    s = bench_breakdown.summarise(rows, objects=400, workers=2)
    assert s["mean_s_per_scene"]["reset"] == 7.0 and s["mean_s_per_scene"]["reset:rgb_left"] == 1.5
    assert abs(s["share_of_scene"]["reset"] - 7.0 / 15.0) < 1e-12 and "reset:rgb_left" not in s["share_of_scene"]
    assert abs(sum(s["share_of_scene"].values()) - 1.0) < 1e-12
    assert s["s_per_object_one_worker"] == 6.0 and s["projected_wall_s"]["seconds"] == 1200.0
