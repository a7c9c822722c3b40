"""Outputs never clobber inputs or each other, special files are not replaced, modes are kept,
and every output is checked before any work (holeseq.files, the optimize/validate/calibrate
commands)."""

import json
import os
import signal
import stat
import subprocess
import sys
import time

import pytest

from holeseq import InputError, nc
from holeseq.files import OutputSet, atomic_write
from holeseq.fixtures.sample import PanelSpec, panel_program

from .helpers import DATA, run


@pytest.fixture
def part(tmp_path):
    f = tmp_path / "part.mpf"
    f.write_text(panel_program(PanelSpec(holes=40, seed=1), name="PART"))
    return f


def optimize(capsys, part, *args):
    return run(capsys, "optimize", part, "--time-limit", 0.2, "--quiet", *args)


# -- outputs that are inputs or each other ---------------------------------------------------
@pytest.mark.parametrize("option", ["-o", "--json", "--report"])
def test_no_output_may_be_the_input_program(capsys, part, tmp_path, option):
    before = part.read_bytes()
    others = {"-o": tmp_path / "o.mpf", "--json": None, "--report": None}
    others[option] = part
    args = [a for k, v in others.items() if v is not None for a in (k, v)]
    code, _, err = optimize(capsys, part, *args)
    assert code == 2 and err.startswith("holeseq: error: ") and err.count("\n") == 1
    assert "is the input program: refusing to overwrite the input program" in err
    assert part.read_bytes() == before and not (tmp_path / "o.mpf").exists()


def test_names_of_one_file_are_caught(capsys, part, tmp_path, monkeypatch):
    before = part.read_bytes()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    (tmp_path / "link.mpf").symlink_to(part)
    os.link(part, tmp_path / "hard.mpf")
    for name in ("./part.mpf", "d/../part.mpf", "link.mpf", "hard.mpf"):
        code, _, err = optimize(capsys, "part.mpf", "-o", name)
        assert code == 2 and "refusing to overwrite the input program" in err, name
    assert part.read_bytes() == before


def test_json_and_output_may_not_be_one_file(capsys, part, tmp_path):
    o = tmp_path / "o.mpf"
    code, _, err = optimize(capsys, part, "-o", o, "--json", o)
    assert code == 2 and "--json" in err and "is the same file as -o" in err
    assert not o.exists()


def test_outputs_may_not_be_the_machine_file(capsys, part, tmp_path):
    m = tmp_path / "m.toml"
    m.write_text((DATA.parent.parent / "examples" / "machine.toml").read_text())
    before = m.read_bytes()
    code, _, err = optimize(capsys, part, "-o", m, "--machine", m)
    assert code == 2 and "is the machine file" in err and m.read_bytes() == before
    code, _, err = run(capsys, "calibrate", "--machine", m, "--trace", m, "-o", tmp_path / "x",
                       "--json", tmp_path / "x")  # fmt: skip
    assert code == 2 and "is the same file as -o" in err


# -- special files ---------------------------------------------------------------------------
def test_a_symlink_is_written_through_to_its_target(capsys, part, tmp_path):
    target = tmp_path / "real.mpf"
    target.write_text("old\n")
    link = tmp_path / "link.mpf"
    link.symlink_to(target)
    code, _, err = optimize(capsys, part, "-o", link)
    assert code == 0, err
    assert link.is_symlink() and nc.read(target).n_holes == 40


@pytest.mark.parametrize("kind", ["fifo", "directory"])
def test_fifos_and_directories_are_refused(capsys, part, tmp_path, kind):
    p = tmp_path / "special"
    os.mkfifo(p) if kind == "fifo" else p.mkdir()
    code, _, err = optimize(capsys, part, "-o", p)
    assert code == 2 and ("is a FIFO" if kind == "fifo" else "is a directory") in err
    assert stat.S_ISFIFO(p.stat().st_mode) if kind == "fifo" else p.is_dir()


def test_dev_null_and_stdout_are_written_to_directly(capsys, part):
    code, out, err = optimize(capsys, part, "-o", os.devnull, "--json", "-")
    assert code == 0, err
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
    s = json.loads(out[out.index("{") :])
    assert s["verified"] is True and s["holes"] == 40


# -- modes and read-only files ---------------------------------------------------------------
def test_replaced_files_keep_their_mode_and_new_ones_follow_the_umask(capsys, part, tmp_path):
    o = tmp_path / "o.mpf"
    o.write_text("old\n")
    o.chmod(0o640)
    assert optimize(capsys, part, "-o", o)[0] == 0
    assert stat.S_IMODE(o.stat().st_mode) == 0o640
    old = os.umask(0o027)
    try:
        new = tmp_path / "new.mpf"
        assert optimize(capsys, part, "-o", new)[0] == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(new.stat().st_mode) == 0o640  # 0666 & ~027


def test_read_only_outputs_are_replaced_only_with_force(capsys, part, tmp_path):
    o = tmp_path / "o.mpf"
    o.write_text("keep\n")
    o.chmod(0o444)
    code, _, err = optimize(capsys, part, "-o", o)
    assert code == 2 and "is read-only: refusing to replace it (--force)" in err
    assert o.read_text() == "keep\n"
    assert optimize(capsys, part, "-o", o, "--force")[0] == 0
    assert stat.S_IMODE(o.stat().st_mode) == 0o444 and nc.read(o).n_holes == 40


# -- every output checked before any work; all or none ----------------------------------------
@pytest.mark.parametrize("option", ["--json", "--report"])
def test_a_missing_folder_fails_before_any_work(capsys, part, tmp_path, monkeypatch, option):
    import holeseq.pipeline.optimizer as opt

    def never(*a, **k):
        raise AssertionError("the search ran")

    monkeypatch.setattr(opt, "optimize", never)
    o = tmp_path / "o.mpf"
    code, _, err = optimize(capsys, part, "-o", o, option, tmp_path / "no" / "x")
    assert code == 2 and "does not exist" in err and not o.exists()


def test_empty_names_are_errors(capsys, part, tmp_path):
    for args in (["-o", ""], ["-o", tmp_path / "o.mpf", "--json", ""]):
        code, _, err = optimize(capsys, part, *args)
        assert code == 2 and "the file name is empty" in err


def test_output_set_writes_all_or_none(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    with pytest.raises(RuntimeError), OutputSet({"-o": a, "--json": b}) as out:
        out.stage("-o", "A")
        raise RuntimeError  # e.g. Ctrl-C before the second output
    assert not a.exists() and not b.exists() and list(tmp_path.iterdir()) == []
    with OutputSet({"-o": a, "--json": b}) as out:
        out.stage("-o", "A")
        out.stage("--json", "B")
        out.commit()
    assert a.read_text() == "A" and b.read_text() == "B"
    with pytest.raises(InputError, match="x' is the same file as -o"):
        OutputSet({"-o": tmp_path / "x", "--json": tmp_path / "." / "x"})
    atomic_write(a, "again")
    assert a.read_text() == "again" and sorted(p.name for p in tmp_path.iterdir()) == ["a", "b"]


# -- interrupts: SIGINT or SIGTERM at any moment -----------------------------------------------
@pytest.mark.parametrize(("sig", "after", "extra"), [
    (signal.SIGTERM, 0.5, ()), (signal.SIGINT, 3.0, ()), (signal.SIGTERM, 6.0, ()),
    (signal.SIGINT, 9.0, ("--time-optimal", "--report")),  # s4 workers, the report
])  # fmt: skip
def test_an_interrupt_writes_nothing_or_a_verified_program_no_slower(tmp_path, sig, after, extra):
    """Whenever the signal comes (start-up, matrix, search, writing): exit 130, no temporary
    file left, and either no output at all or a verified program no slower than the input
    with a complete JSON summary (null where unknown)."""
    part = tmp_path / "part.mpf"
    # 1000 holes: busy at every instant asked (a 300-hole part is proven within 0.1 % and
    # done in about 3 s, before most of them)
    part.write_text(panel_program(PanelSpec(holes=1000, seed=3), name="PART"))
    o, js = tmp_path / "o.mpf", tmp_path / "s.json"
    cmd = [sys.executable, "-m", "holeseq_launcher", "optimize", str(part), "-o", str(o),
           "--json", str(js), "--time-limit", "20" if not extra else "2", "--quiet"]  # fmt: skip
    if extra:
        cmd += [extra[0], extra[1], str(tmp_path / "r.html")]
    # the signals as a terminal delivers them: a test run started in the background (as by
    # a CI script's `&`) inherits SIGINT ignored, and holeseq rightly keeps it ignored then
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip
    time.sleep(after)
    finished = proc.poll() is not None  # a fast machine may be done already
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    # 130; or, where the run had finished (or was exiting) when the signal came, its outputs
    if proc.returncode != 130:
        assert (finished or proc.returncode == -sig) and o.exists(), (proc.returncode, err)
    assert "Traceback" not in err and "internal error" not in err
    left = sorted(p.name for p in tmp_path.iterdir())
    written = ["o.mpf", "part.mpf", *(["r.html"] if extra else []), "s.json"]
    assert left in (["part.mpf"], written)
    if o.exists():
        s = json.loads(js.read_text())
        assert s["verified"] is True and (s["interrupted"] or proc.returncode != 130)
        assert s["optimized_travel_s"] <= s["original_travel_s"]
        nc.verify(nc.read(part), nc.read(o))
    else:
        assert "nothing written" in err or "interrupted" in err


# -- values and options -------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_time_limit_must_be_finite(capsys, part, tmp_path, value):
    code, _, err = run(capsys, "optimize", part, "-o", tmp_path / "o.mpf", "--time-limit", value)
    assert code == 2 and err.count("\n") == 1
    assert "Invalid value for '--time-limit'" in err and not (tmp_path / "o.mpf").exists()


@pytest.mark.parametrize("method", ["zigzag", "nn-distance"])
def test_every_method_of_the_registry_runs(capsys, part, tmp_path, method):
    o = tmp_path / "o.mpf"
    code, _, err = optimize(capsys, part, "-o", o, "--method", method)
    assert code == 0, err
    nc.verify(nc.read(part), nc.read(o))


def test_a_one_hole_program_gets_its_report(capsys, tmp_path):
    f = tmp_path / "one.mpf"
    f.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\nM30\n")
    code, _, err = optimize(capsys, f, "-o", tmp_path / "o.mpf", "--report", tmp_path / "r.html")
    assert code == 0, err
    assert err == "" and "Plotly.newPlot" in (tmp_path / "r.html").read_text()


def test_values_beyond_any_travel_and_long_lines(capsys, tmp_path):
    f = tmp_path / "big.mpf"
    f.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C=1EX300\nM64\nM30\n")
    code, _, err = run(capsys, "inspect", f)
    assert code == 2 and err == f"holeseq: error: {f}:2: C value '1EX300' is beyond any travel\n"
    f.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C0 #" + "A" * 100_000 + "\nM64\nM30\n")
    code, _, err = run(capsys, "inspect", f)
    assert (
        code == 2 and err.count("\n") == 1 and len(err) < 500 and "unexpected character '#'" in err
    )


def test_a_utf8_byte_order_mark_is_read_and_kept(capsys, tmp_path):
    f = tmp_path / "bom.mpf"
    f.write_bytes(b"\xef\xbb\xbfTRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\nG0 X1 Y0 Z0 B0 C0\nM64\nM30\n")
    o = tmp_path / "o.mpf"
    code, _, err = optimize(capsys, f, "-o", o)
    assert code == 0, err
    assert o.read_bytes().startswith(b"\xef\xbb\xbfTRAORI\n") and nc.read(o).n_holes == 2
