"""``fsw-ident history``: load tests and monitored welds on one time axis, by the time their logs
were recorded, whatever the order they were appended in."""

from conftest import NOMINAL_K, NOMINAL_STIFFNESS

from fsw_ident.cli import main as ident
from fsw_ident.lifecycle.history import WELD, append_calibration, read_history, recorded_time
from fsw_ident.model import read_stiffness


def _entry(recorded, kind=None):
    entry = {"recorded": recorded, "k_theta": list(NOMINAL_K), "k_theta_std": [None] * 6,
             "interval95": [[None, None]] * 6, "identified": [True] * 6}
    return entry if kind is None else {**entry, "kind": kind}


def test_recorded_times_are_read_with_their_zone():
    assert recorded_time("2026-01-01T00:00:00Z") == 1767225600.0
    assert recorded_time("2026-01-01T01:00:00+01:00") == 1767225600.0
    assert recorded_time("2026-01-01T00:00:00") == 1767225600.0          # no zone: UTC
    assert recorded_time("yesterday") is None and recorded_time(None) is None


def test_history_lists_load_tests_and_welds_by_their_recorded_time(capsys, tmp_path):
    history = tmp_path / "history"
    nominal = read_stiffness(NOMINAL_STIFFNESS)
    appended = [("2026-03-01T08:00:00Z", None),               # 1: load test, appended first
                ("2026-01-15T10:00:00Z", WELD),               # 2: a weld recorded before it
                ("2026-02-01T00:30:00+01:00", None),          # 3: 2026-01-31T23:30Z
                (None, WELD)]                                  # 4: no recorded time: last
    for recorded, kind in appended:
        append_calibration(history, nominal, "zk3000_500", _entry(recorded, kind))
    assert [e["number"] for e in read_history(history).in_recorded_order()] == [2, 3, 1, 4]
    code = ident(["history", str(history), "--plot", str(tmp_path / "history.png")])
    out = capsys.readouterr().out
    assert code == 0
    rows = [line.split()[0] for line in out.splitlines()[2:6]]
    assert rows == ["2", "3", "1", "4"]
    assert [line.split()[1] for line in out.splitlines()[2:6]] == [
        "2026-01-15T10:00:00Z", "2026-01-31T23:30:00Z", "2026-03-01T08:00:00Z", "-"]
    assert [line.split()[2] for line in out.splitlines()[2:6]] == ["weld", "load", "load",
                                                                   "weld"]
    assert (tmp_path / "history.png").stat().st_size > 0
    assert [e["number"] for e in read_history(history).entries] == [1, 2, 3, 4]  # unchanged
