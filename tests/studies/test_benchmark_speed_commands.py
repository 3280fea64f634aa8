"""The backend and cold-start speed commands refuse bad options before timing anything."""
from studies.speed import backends_speed, cold_start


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
