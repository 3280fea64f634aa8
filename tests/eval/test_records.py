import gzip
import json

import numpy as np
import pytest

from eval.records import RecordError, RecordWriter, drop_incomplete_tail, make_record, read_records, validate_record

POSE = {"R": np.eye(3), "t": np.array([0.0, 0.1, 0.6]), "extents": np.array([0.08, 0.2, 0.08])}


def good(**over):
    rec = {"scene": "s0", "estimator": "oracle", "category": "bottle", "object": 1,
           "gt": {**POSE, "handle_visible": False}, "pred": {**POSE, "score": 0.9},
           "grasp": {"success": True, "reason": "held"}, "latency_s": 0.2}
    rec.update(over)
    return make_record(**rec)


def write_lines(path, records):
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    return path


def test_round_trip_keeps_extra_fields(tmp_path):
    path = tmp_path / "r.jsonl"
    with RecordWriter(path) as w:
        w.write(good())
        w.write(good(object=2, pred=None, grasp=None, latency_s=None, error="no detection"))
        w.write(good(object="spurious-0", gt=None, extras={"slot": 3}))
    with RecordWriter(path) as w:                 # appends
        w.write(good(scene=7))
    recs = read_records(path)
    assert [r["object"] for r in recs] == [1, 2, "spurious-0", 1]
    assert recs[0]["gt"]["R"] == np.eye(3).tolist() and recs[0]["pred"]["score"] == 0.9
    assert recs[1]["error"] == "no detection" and recs[2]["extras"] == {"slot": 3}
    assert recs[0]["grasp"] == {"success": True, "reason": "held"}


def test_gzip_records_read_as_the_plain_file_and_name_their_bad_lines(tmp_path):
    plain = write_lines(tmp_path / "r.jsonl", [good(), good(object=2)])
    packed = tmp_path / "r.jsonl.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    assert read_records(packed) == read_records(plain)
    packed.write_bytes(gzip.compress(plain.read_bytes() + b"{not json}\n"))
    with pytest.raises(RecordError, match="line 3"):
        read_records(packed)


def _bad_line(tmp_path, bad, field, n_before=2):
    ok = [good(object=i) for i in range(n_before)]
    path = write_lines(tmp_path / "bad.jsonl", ok + [bad])
    with pytest.raises(RecordError) as e:
        read_records(path)
    msg = str(e.value)
    assert str(path) in msg and f"line {n_before + 1}" in msg and f"field '{field}'" in msg, msg
    assert e.value.line == n_before + 1 and e.value.field == field
    return msg


@pytest.mark.parametrize("change,field", [
    (lambda r: r.pop("latency_s"), "latency_s"),
    (lambda r: r.update(category="bowl"), "category"),
    (lambda r: r.update(estimator=""), "estimator"),
    (lambda r: r.update(scene=None), "scene"),
    (lambda r: r["gt"].update(R=[[1, 0], [0, 1]]), "gt.R"),
    (lambda r: r["gt"].update(R=[[2, 0, 0], [0, 1, 0], [0, 0, 1]]), "gt.R"),
    (lambda r: r["gt"].update(t=[0, 0, float("nan")]), "gt.t[2]"),
    (lambda r: r["gt"].update(extents=[0.1, -0.2, 0.1]), "gt.extents"),
    (lambda r: r["gt"].pop("handle_visible"), "gt.handle_visible"),
    (lambda r: r["gt"].update(handle_visible=1), "gt.handle_visible"),
    (lambda r: r["pred"].update(t=[0, float("inf"), 0]), "pred.t[1]"),
    (lambda r: r["pred"]["R"][1].__setitem__(2, "x"), "pred.R[1][2]"),
    (lambda r: r["pred"].update(score=True), "pred.score"),
    (lambda r: r["pred"].pop("score"), "pred.score"),
    (lambda r: r.update(gt=None, pred=None), "pred"),
    (lambda r: r.update(grasp={"success": "yes"}), "grasp.success"),
    (lambda r: r.update(latency_s=-1), "latency_s"),
    (lambda r: r.update(object=None), "object"),
])
def test_malformed_record_names_file_line_and_field(tmp_path, change, field):
    rec = json.loads(json.dumps(good(object=99)))
    change(rec)
    _bad_line(tmp_path, rec, field)


def test_malformed_lines(tmp_path):
    ok = json.dumps(good()) + "\n"
    cases = {"not json": (ok + "{oops\n", 2), "blank": (ok + "\n" + ok, 2), "array": (ok + "[1, 2]\n", 2),
             "truncated": (ok + ok[:40], 2)}
    cases["latin-1"] = (ok + '{"scene": "caf\xe9"}\n', 2)
    for name, (text, line) in cases.items():
        path = tmp_path / f"{name}.jsonl"
        path.write_bytes(text.encode("latin-1"))
        with pytest.raises(RecordError, match=f"line {line}") as e:
            read_records(path)
        assert str(path) in str(e.value)


def test_duplicate_ground_truth_record_is_an_error(tmp_path):
    path = write_lines(tmp_path / "dup.jsonl", [good(), good(object=2), good()])
    with pytest.raises(RecordError, match="first on line 1") as e:
        read_records(path)
    assert e.value.line == 3 and e.value.field == "object"
    assert len(read_records(path, check_duplicates=False)) == 3


def test_writer_refuses_bad_records_and_incomplete_tails(tmp_path):
    path = tmp_path / "w.jsonl"
    with RecordWriter(path) as w:
        with pytest.raises(RecordError, match="pred.t"):
            w.write({**good(), "pred": {**POSE, "t": [0, np.nan, 0], "score": 1.0}})
        w.write(good())
    assert len(read_records(path)) == 1
    with open(path, "a") as f:
        f.write('{"scene": "s1", "estim')                 # a writer died mid-line
    with pytest.raises(RecordError, match="incomplete"):
        RecordWriter(path)
    assert drop_incomplete_tail(path) and not drop_incomplete_tail(path)
    with RecordWriter(path) as w:
        w.write(good(scene="s1"))
    assert len(read_records(path)) == 2


def test_validate_normalises_numbers():
    rec = validate_record(json.loads(json.dumps(good())) | {"latency_s": 1})
    assert isinstance(rec["latency_s"], float) and isinstance(rec["gt"]["R"][0][0], float)
