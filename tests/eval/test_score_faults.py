"""eval.score on damaged inputs and a full disk: a one-line `error:` naming the file, exit 2, and
the outputs of an earlier run left whole."""
import errno
import gzip
import json
from pathlib import Path

import pytest

from eval.records import RecordWriter
from eval.score import main
from tests.eval.test_score import hand_records


def _records_file(path: Path) -> Path:
    with RecordWriter(path, append=False) as writer:
        for record in hand_records():
            writer.write(record)
    return path


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_a_truncated_gzip_a_plain_file_named_gz_and_an_empty_file_are_named_errors(tmp_path, capsys):
    data = gzip.compress(_records_file(tmp_path / "records.jsonl").read_bytes())
    cut = tmp_path / "cut.jsonl.gz"
    cut.write_bytes(data[: len(data) // 2])
    plain = tmp_path / "plain.jsonl.gz"
    plain.write_bytes((tmp_path / "records.jsonl").read_bytes())
    empty = tmp_path / "empty.jsonl"
    empty.write_bytes(b"")
    for path, message in ((cut, "not a complete gzip file"), (plain, "not a complete gzip file"),
                          (empty, "holds no records")):
        assert main([str(path), "--no-plots"]) == 2
        err = _one_line_error(capsys)
        assert str(path) in err and message in err


def _full_disk(monkeypatch):
    """Every text write stops half way with ENOSPC, as on a full disk."""
    def write_text(self, text, *args, **kwargs):
        with open(self, "w") as f:
            f.write(text[: len(text) // 2])
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(Path, "write_text", write_text)


def test_a_full_disk_names_the_file_and_keeps_the_earlier_outputs_whole(tmp_path, capsys, monkeypatch):
    records, out = _records_file(tmp_path / "records.jsonl"), tmp_path / "scores"
    assert main([str(records), "--out", str(out), "--no-plots"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(before) == {"metrics.json", "table.md", "curves.json"}
    capsys.readouterr()
    _full_disk(monkeypatch)
    assert main([str(records), "--out", str(out), "--no-plots", "--protocol", "nocs"]) == 2
    err = _one_line_error(capsys)
    assert "No space left on device" in err and str(out / "metrics.json") in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # no torn file, no temporary left
    json.loads((out / "metrics.json").read_text())


def test_a_plot_that_fails_half_written_leaves_the_earlier_png(tmp_path, capsys, monkeypatch):
    import matplotlib.figure

    records, out = _records_file(tmp_path / "records.jsonl"), tmp_path / "scores"
    assert main([str(records), "--out", str(out)]) == 0
    png = out / "curves_mean.png"
    earlier = png.read_bytes()
    capsys.readouterr()
    real = matplotlib.figure.Figure.savefig

    def savefig(self, fname, *args, **kwargs):
        real(self, fname, *args, **kwargs)
        Path(fname).write_bytes(Path(fname).read_bytes()[:100])
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    assert main([str(records), "--out", str(out)]) == 2
    err = _one_line_error(capsys)
    assert "No space left on device" in err and "curves_" in err and ".png" in err
    assert png.read_bytes() == earlier and not list(out.glob(".*.tmp"))


def test_a_full_disk_while_recording_names_the_records_file(tmp_path, monkeypatch):
    class FullDisk:
        def write(self, text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            pass
    path = tmp_path / "records.jsonl"
    writer = RecordWriter(path)
    monkeypatch.setattr(writer, "_f", FullDisk())
    with pytest.raises(OSError, match="No space left on device") as caught:
        writer.write(hand_records()[0])
    assert caught.value.filename == str(path)
