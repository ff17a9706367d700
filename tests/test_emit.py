import json
import os

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcodetraj.emit import table_csv
from gcodetraj.emit.atomic import atomic_write
from gcodetraj.emit.report import write_report
from gcodetraj.emit.sample import Table, TableFormatError, sample
from gcodetraj.emit.table_csv import COLUMNS, format_numbers, read_csv, write_csv
from gcodetraj.emit.table_npz import read_npz, write_npz
from gcodetraj.trajectory import Trajectory, TrajectoryPiece


def _traj():
    ctrl = np.array([[0, 0, 0]] * 3 + [[1, 2, 0], [4, -1, 0.5]] + [[5, 0, 1]] * 3, dtype=float)
    return Trajectory([TrajectoryPiece(ctrl, 0.0375, 3, ((0.0, 7), (0.6, 8))), TrajectoryPiece.dwell((5, 0, 1), 0.01, 9)])


def _table():
    table = sample(_traj(), 0.001, source="part.nc")
    table.meta.update({"mode": "coupled", "tolerance_mm": 0.05})
    return table


def test_sample_rows_and_values():
    traj = _traj()
    table = sample(traj, 0.001)
    assert table.t[0] == 0 and table.t[-1] == traj.duration
    # k * period as the decimal product: 0.009, never 0.009000000000000001
    np.testing.assert_array_equal(table.t[:-1], [float(f"{k}e-3") for k in range(len(table) - 1)])
    assert 0 < table.t[-1] - table.t[-2] <= 0.001
    p, v, a, j = traj.at(table.t)
    for got, want in zip((table.p, table.v, table.a, table.j), (p, v, a, j)):
        np.testing.assert_array_equal(got, want)
    assert set(table.line.tolist()) == {7, 8, 9}
    assert table.meta == {"period_s": 0.001, "source": "-", "motion_time_s": traj.duration}


def test_sample_on_an_exact_multiple_has_no_duplicate_row():
    ctrl = np.array([[0, 0, 0]] * 3 + [[1, 0, 0]] * 3, dtype=float)
    table = sample(Trajectory([TrajectoryPiece(ctrl, 0.5)]), 0.125)
    assert table.t.tolist() == [0, 0.125, 0.25, 0.375, 0.5]


def test_csv_header_contract(tmp_path):
    path = tmp_path / "out.csv"
    write_csv(_table(), path)
    lines = path.read_text().splitlines()
    assert lines[:8] == [
        "# format: gcodetraj-setpoints-1",
        "# units: mm",
        "# period_s: 0.001",
        "# source: part.nc",
        f"# motion_time_s: {_traj().duration!r}",
        "# mode: coupled",
        "# tolerance_mm: 0.05",
        ",".join(COLUMNS),
    ]
    assert lines[8].startswith("0,0,0,0,0,0,0,0,0,0,")
    assert lines[8].endswith(",7")


def test_csv_round_trip_is_exact_and_bytes_are_stable(tmp_path):
    table = _table()
    first, second = tmp_path / "a.csv", tmp_path / "b.csv"
    write_csv(table, first)
    back = read_csv(first)
    for name in ("t", "p", "v", "a", "j", "line"):
        np.testing.assert_array_equal(getattr(back, name), getattr(table, name))
    assert back.meta["period_s"] == 0.001 and back.meta["motion_time_s"] == table.meta["motion_time_s"]
    write_csv(back, second)
    assert first.read_bytes() == second.read_bytes()
    write_csv(table, second)
    assert first.read_bytes() == second.read_bytes()


@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=50))
def test_numbers_are_shortest_round_trip(values):
    text = format_numbers(values)
    assert [float(s) for s in text] == [v + 0.0 for v in values]  # -0.0 reads back as 0
    assert all(s == repr(v) or float(s) == int(s) for s, v in zip(text, values))


def test_number_text():
    assert format_numbers([-0.0, 0.0, 3.0, -2.5, 1e-7, 0.1 + 0.2, 2.0**60]) == [
        "0", "0", "3", "-2.5", "1e-07", "0.30000000000000004", "1.152921504606847e+18"]


def test_stdout(capsys):
    write_csv(_table(), "-")
    assert capsys.readouterr().out.startswith("# format: gcodetraj-setpoints-1\n")


def test_failed_write_leaves_nothing(tmp_path, monkeypatch):
    path = tmp_path / "out.csv"
    calls = []

    def boom(values):
        calls.append(1)
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(table_csv, "format_numbers", boom)
    with pytest.raises(RuntimeError):
        write_csv(_table(), path)
    assert calls and os.listdir(tmp_path) == []
    path.write_text("old")
    with pytest.raises(RuntimeError):
        write_csv(_table(), path)
    assert os.listdir(tmp_path) == ["out.csv"] and path.read_text() == "old"


def test_atomic_write_replaces_in_one_step(tmp_path):
    path = tmp_path / "x.txt"
    with atomic_write(path) as f:
        f.write("half")
        assert not path.exists()
    assert path.read_text() == "half" and os.listdir(tmp_path) == ["x.txt"]
    with pytest.raises(Exception, match="cannot write"):
        with atomic_write(tmp_path / "missing" / "x.txt") as f:
            f.write("never")


@pytest.mark.parametrize(
    "edit, message, row",
    [
        (lambda ls: ["# format: other-1"] + ls[1:], "not a gcodetraj-setpoints-1 table", 1),
        (lambda ls: [x for x in ls if not x.startswith("# period_s")], "period_s", 1),
        (lambda ls: ls[:7] + ["t,x,y,z"] + ls[8:], "expected the column row", 8),
        (lambda ls: ls[:10] + [ls[10].replace(",", ",abc,", 1)] + ls[11:], "expected 14 values", 11),
        (lambda ls: ls[:10] + [ls[10].replace(",", ",x", 1)] + ls[11:], "not a number", 11),
        (lambda ls: ls[:10] + [ls[10].rsplit(",", 1)[0] + ",7.5"] + ls[11:], "whole number", 11),
        (lambda ls: ls[:10] + [",".join(["0.002", "nan"] + ls[10].split(",")[2:])] + ls[11:], "not finite", 11),
        (lambda ls: ls[:8], "no rows", 8),
    ],
)
def test_bad_tables_name_file_and_row(tmp_path, edit, message, row):
    path = tmp_path / "bad.csv"
    write_csv(_table(), path)
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    with pytest.raises(TableFormatError, match=message) as err:
        read_csv(path)
    assert err.value.spot.file == str(path) and err.value.spot.line == row
    assert str(err.value).startswith(f"{path}:{row}:") or row == 1


def test_unreadable_files(tmp_path):
    with pytest.raises(TableFormatError, match="cannot read"):
        read_csv(tmp_path / "nope.csv")
    bad = tmp_path / "bin.csv"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(TableFormatError, match="UTF-8"):
        read_csv(bad)
    with pytest.raises(TableFormatError, match="cannot read"):
        read_npz(bad)


def test_npz_round_trip_and_stable_bytes(tmp_path):
    table = _table()
    first, second = tmp_path / "a.npz", tmp_path / "b.npz"
    write_npz(table, first)
    back = read_npz(first)
    for name in ("t", "p", "v", "a", "j", "line"):
        np.testing.assert_array_equal(getattr(back, name), getattr(table, name))
    assert back.meta == table.meta
    write_npz(back, second)
    assert first.read_bytes() == second.read_bytes()


def test_table_shapes_are_checked():
    with pytest.raises(ValueError):
        Table(np.zeros(3), np.zeros((3, 2)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3))


def test_report_is_deterministic_json(tmp_path):
    path = tmp_path / "r.json"
    report = {"b": np.float64(1.5), "a": [np.int64(2), np.inf], "c": {"z": np.array([1.0, 2.0]), "y": (1, 2)}}
    write_report(report, path)
    text = path.read_text()
    assert json.loads(text) == {"a": [2, "inf"], "b": 1.5, "c": {"y": [1, 2], "z": [1.0, 2.0]}}
    assert text.index('"a"') < text.index('"b"') < text.index('"c"') and text.endswith("}\n")
    write_report(dict(reversed(list(report.items()))), tmp_path / "s.json")
    assert (tmp_path / "s.json").read_text() == text


def test_an_interrupt_inside_the_cleanup_still_removes_the_temporary_file(tmp_path, monkeypatch):
    """After Ctrl-C the CLI raises the interrupt again every 0.1 s; on a loaded machine one can land
    in the removal of the temporary file (CI saw one left behind)."""
    real_unlink = os.unlink
    hits = []

    def interrupted_unlink(path, *a, **kw):
        if not hits:
            hits.append(path)
            raise KeyboardInterrupt
        return real_unlink(path, *a, **kw)

    monkeypatch.setattr(os, "unlink", interrupted_unlink)
    with pytest.raises(KeyboardInterrupt):
        with atomic_write(tmp_path / "x.txt") as f:
            f.write("partial")
            raise KeyboardInterrupt
    assert hits and os.listdir(tmp_path) == []
