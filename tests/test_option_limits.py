"""Nonsense numbers from the user, on the command line and in files, are refused up front with
one line naming the option, file or key, and exit code 2."""

import pytest
from conftest import ROBOT_MDH, ROOT

from fsw_ident.cli import main as ident
from fsw_plan.cli import main as plan

EVALUATE = ["evaluate", "--q", "0,-1.2,1.6,0,0.8,0", "--normal", "0,0,1"]


@pytest.mark.parametrize("program, argv, message", [
    (ident, ["fit", "x.mcap", "--min-hold", "nan"], "--min-hold: must be a number > 0"),
    (ident, ["fit", "x.mcap", "--min-hold", "inf"], "--min-hold: must be a number > 0"),
    (ident, ["fit", "x.mcap", "--min-hold", "-1"], "--min-hold: must be a number > 0"),
    (ident, ["inspect", "x.mcap", "--min-hold", "0"], "--min-hold: must be a number > 0"),
    (ident, ["fit", "x.mcap", "--cv", "1"], "--cv: must be a whole number in 2 .. 1000"),
    (ident, ["design", "--candidates", "10000000"], "--candidates: must be a whole number in"),
    (ident, ["recalibrate", "x.mcap", "--history", "h", "--lock-timeout", "inf"],
     "--lock-timeout: must be a number in 0 .. 86400"),
    (plan, ["--out", "p", "--generations", "1000000000"],
     "--generations: must be a whole number in 2 .. 10000"),
    (plan, ["--out", "p", "--population", "10000000"],
     "--population: must be a whole number in 4 .. 5000"),
    (plan, ["--out", "p", "--generations", "10**9"], "'10**9' is not a whole number"),
    (plan, ["--out", "p", "--min-wrist", "nan"], "--min-wrist: must be a number in 0 .. 89"),
    (plan, EVALUATE + ["--ratio", "nan"], "--ratio: must be a number in 0 .. 100"),
])
def test_option_values_out_of_range_are_refused(capsys, tmp_path, monkeypatch, program, argv,
                                                message):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_:
        program(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, message", [
    (["--out", "p", "--population", "5000", "--generations", "5000"],
     "--population 5000 x --generations 5000 is more than the 1e+06 evaluations"),
    (EVALUATE + ["--wrench", "1e308,0,0,0,0,0"],
     "--wrench: 1e+308 is beyond the largest magnitude accepted here, 1e+09"),
    (EVALUATE + ["--normal=nan,0,1"], "--normal: values must be finite"),
])
def test_values_checked_after_parsing_are_one_line(capsys, tmp_path, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    assert plan(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_evaluate_suggests_deg_for_angles_that_look_like_degrees(capsys):
    assert plan(["evaluate", "--q", "10,-60,90,0,45,0", "--normal", "0,0,1"]) == 2
    assert "these look like degrees: add --deg" in capsys.readouterr().err
    assert plan(["evaluate", "--q", "0,-3.5,1.6,0,0.8,0", "--normal", "0,0,1"]) == 2
    assert "look like degrees" not in capsys.readouterr().err     # radians, simply outside


@pytest.mark.parametrize("old, new, message", [
    ("alpha = -90.0", "alpha = nan", "joint 2: 'alpha' must be a finite number, got nan"),
    ("d = 1045.0", "d = inf", "joint 1: 'd' must be a finite number, got inf"),
    ("a = 500.0", "a = 1e300", "joint 2: 'a' = 1e+300 is beyond 1e+06 in magnitude"),
    ("upper = 20.0", "upper = -140.0", "joint 2: 'lower' must be below 'upper'"),
])
def test_a_modified_dh_table_with_nonsense_numbers_names_the_file_and_key(
        tmp_path, capsys, old, new, message):
    table = tmp_path / "robot.mdh.toml"
    text = ROBOT_MDH.read_text()
    assert old in text
    table.write_text(text.replace(old, new, 1))
    assert ident(["robot", str(table)]) == 2
    err = capsys.readouterr().err
    assert f"robot table {table}: {message}" in err and "Traceback" not in err


@pytest.mark.parametrize("old, new, message", [
    ("hold_s = 1.5", "hold_s = nan", "'hold_s' must be a number > 0 and <= 3600 s, got nan"),
    ("increments = [0.5, 1.0]", "increments = [0.5, inf]", "'increments' has values that are "
                                                         "not finite"),
])
def test_a_protocol_with_nonsense_numbers_is_refused(tmp_path, capsys, old, new, message):
    protocol = tmp_path / "p.toml"
    text = (ROOT / "protocols" / "sample.toml").read_text()
    assert old in text
    protocol.write_text(text.replace(old, new, 1))
    assert ident(["design", "--protocol", str(protocol)]) == 2
    assert message in capsys.readouterr().err


def test_a_stiffness_file_nested_too_deeply_or_with_huge_numbers(tmp_path, capsys):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 10_000 + "]" * 10_000)
    huge = tmp_path / "huge.json"
    huge.write_text('{"joint_names": ["joint_1"], "k_theta": [1' + "0" * 5000 + "]}")
    for path, message in ((deep, "nested too deeply"), (huge, "not usable JSON")):
        assert plan(["evaluate", "--stiffness", str(path)] + EVALUATE[1:]) == 2
        err = capsys.readouterr().err
        assert f"stiffness file {path}: {message}" in err and "Traceback" not in err
