import json

import pytest

from holeseq.version import __version__

from .helpers import run


def test_version(capsys):
    code, out, _ = run(capsys, "--version")
    assert code == 0 and __version__ in out


@pytest.mark.parametrize(
    "cmd",
    [[], ["inspect"], ["sample"], ["sample", "panel"], ["validate"], ["calibrate"], ["move"],
     ["optimize"], ["estimate"]],
)  # fmt: skip
def test_help_everywhere(capsys, cmd):
    code, out, _ = run(capsys, *cmd, "--help")
    assert code == 0 and "Usage:" in out


FIRING = "G4,M64,M65,H,L100,FIRE_HOLE,PULSE"  # tests/data/bracket.mpf's firing words


def test_inspect_says_why_holes_split_and_how_to_change_it(capsys, data_dir):
    """With the default firing words, bracket.mpf's L100 and FIRE_HOLE(12) are not firing:
    holes are not moved across them, and inspect says so with the fix."""
    code, out, _ = run(capsys, "inspect", str(data_dir / "bracket.mpf"), "--json")
    assert code == 0
    d = json.loads(out)
    assert d["holes"] == 2 and d["firing_words"][:3] == ["G4", "M64", "M65"]
    assert d["splits"][0].startswith(
        "line 13: L100 P2 is not a firing word, holes are not moved across it; if it fires "
        "the laser, add it to [nc] firing"
    )
    code, out, _ = run(capsys, "inspect", str(data_dir / "bracket.mpf"), "--firing", FIRING)
    assert code == 0 and "split 1: line 17: a positioning block not followed by a firing" in out


def test_inspect_json(capsys, data_dir):
    code, out, _ = run(capsys, "inspect", str(data_dir / "bracket.mpf"), "--json",
                       "--firing", FIRING)  # fmt: skip
    assert code == 0
    d = json.loads(out)
    assert d["holes"] == 5 and d["groups"] == 2 and d["group_sizes"] == [3, 2]
    assert d["orientation_mode"] == "ORIWKS" and d["transformation"] == "TRAORI"
    assert d["firing_time_s"] == pytest.approx(1.0)
    assert d["workpiece_range"]["b"] == [-20.0, 45.0]
    assert set(d["machine_range"]) == {"X", "Y", "Z", "B", "C"}


def test_inspect_reports_reach_problems(capsys, tmp_path):
    f = tmp_path / "far.mpf"
    f.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\nG0 X900 Y0 Z0 B0 C0\nM64\nM30\n")
    code, out, _ = run(capsys, "inspect", str(f), "--json")
    assert code == 0
    w = json.loads(out)["warnings"]
    assert w == ["line 4: X = 900 mm beyond the max travel 500 mm"]


def test_inspect_table(capsys, data_dir):
    code, out, _ = run(capsys, "inspect", str(data_dir / "bracket.mpf"), "--firing", FIRING)
    assert code == 0 and "5 holes in 2 group(s)" in out and "x [mm]" in out


def test_bad_program_is_one_line_exit_2(capsys, tmp_path):
    f = tmp_path / "bad.mpf"
    f.write_text("TRAORI\nG0 X1..2 Y0 Z0 B0 C0\nM64\n")
    code, out, err = run(capsys, "inspect", str(f))
    assert code == 2 and out == ""
    assert err.strip() == f"holeseq: error: {f}:2: malformed number '1..2' for address X"


def test_sample_panel_writes_mpf_and_csv(capsys, tmp_path):
    mpf, csv = tmp_path / "p.mpf", tmp_path / "p.csv"
    assert run(capsys, "sample", "panel", "--holes", "40", "-o", str(mpf))[0] == 0
    assert run(capsys, "sample", "panel", "--holes", "40", "-o", str(csv))[0] == 0
    for f in (csv, mpf):
        code, out, _ = run(capsys, "inspect", str(f), "--json")
        assert code == 0 and json.loads(out)["holes"] == 40


def test_usage_error_exit_2(capsys):
    code, _, err = run(capsys, "inspect", "--bogus")
    assert code == 2 and "No such option" in err


def test_move_json(capsys, tmp_path):
    trace, plot = tmp_path / "t.csv", tmp_path / "m.png"
    args = ["move", "--from", "0,0,0,10,0", "--to", "20,10,-3,40,60", "--json"]
    code, out, _ = run(capsys, *args, "--trace", str(trace), "--plot", str(plot))
    assert code == 0
    d = json.loads(out)
    assert set(d) >= {"duration_s", "strategy", "path", "limiting_axis", "ratios"}
    assert d["strategy"] == "s3" and d["path"] == "tcp-great-circle"
    assert set(d["ratios"]) == {"X", "Y", "Z", "B", "C"}
    peak = max(max(r.values()) for r in d["ratios"].values())
    assert 0.98 <= peak <= 1.001
    assert max(d["ratios"][d["limiting_axis"]].values()) == peak
    header = trace.read_text().splitlines()[0]
    assert header.startswith("t_s,X,Y,Z,B,C,vX")
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_move_strategies_order(capsys):
    times = {}
    for s in ("s1", "s2", "s3", "s4"):
        code, out, _ = run(capsys, "move", "--from", "0,0,0,10,0", "--to", "20,10,-3,40,60",
                           "-s", s, "--json")  # fmt: skip
        assert code == 0
        times[s] = json.loads(out)["duration_s"]
    assert times["s1"] <= times["s4"] < times["s3"]
    code, out, _ = run(capsys, "move", "--from", "0,0,0,10,0", "--to", "20,10,-3,40,60", "-s", "s2")
    assert "> limit" in out  # s2 breaks a limit on this move, and says so


@pytest.mark.parametrize(
    ("arg", "match"),
    [
        ("1,2,3", "--from '1,2,3': give five numbers"),
        ("1,2,x,4,5", "--from '1,2,x,4,5': z = 'x' is not a number"),
        ("1,2,nan,4,5", "--from '1,2,nan,4,5': z = 'nan' is not finite"),
        ("0,0,0,150,0", "hole 1 needs B = 150 deg, beyond the max travel 120 deg"),
    ],
)
def test_move_bad_input(capsys, arg, match):
    code, _, err = run(capsys, "move", "--from", arg, "--to", "0,0,0,0,0")
    assert code == 2 and match in err and err.count("\n") == 1
