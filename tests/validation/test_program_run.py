"""Whole programs run by LinuxCNC 2.9 (recorded headless, tests/data/linuxcnc/run-*): the
estimate of the cycle time with the linuxcnc controller within 0.5 %."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from holeseq import nc
from holeseq.errors import InputError
from holeseq.machine import read_ini
from holeseq.validation import compare_run, recorded_moves

DATA = Path(__file__).parents[1] / "data" / "linuxcnc"
TOOLS = Path(__file__).parents[2] / "tools" / "linuxcnc"
M = read_ini(TOOLS / "holeseq-xyzbc.ini")


@pytest.mark.parametrize(("name", "ini"), [("planner", "holeseq-xyzbc.ini"),
                                           ("opt", "holeseq-xyzbc.ini"),
                                           ("sync", "holeseq-xyzbc.ini"),
                                           ("ac", "holeseq-xyzac.ini")])  # fmt: skip
def test_whole_program_within_half_a_percent(name, ini):
    """150 holes each: on the B/C table the planner's order and the optimized one (M64/M65
    gates) and the planner's with synchronized M62/M63, and a panel programmed for the A/C
    table: every move within a servo cycle, the whole run within 0.5 %; without the time
    LinuxCNC spends around each dwell it would be 2 % short."""
    m = read_ini(TOOLS / ini)
    job = nc.read(DATA / f"run-{name}.ngc", rotary=m.rotary_names)
    assert job.dialect == "linuxcnc" and job.n_holes == 150
    r = compare_run(job, m, DATA / f"run-{name}.csv.gz")
    assert r.move_error_max_ms <= 1.0 + 1e-6
    assert abs(r.error_pct) < 0.5
    assert r.error_without_blocks_pct < -1.5
    assert r.between_blocks_s == pytest.approx(150 * 1.8 * 0.010)


def test_the_optimized_order_runs_faster_in_linuxcnc_too():
    runs = {n: compare_run(nc.read(DATA / f"run-{n}.ngc", rotary=M.rotary_names), M,
                           DATA / f"run-{n}.csv.gz") for n in ("planner", "opt")}  # fmt: skip
    assert runs["opt"].measured_s < runs["planner"].measured_s
    saved = runs["planner"].measured_s - runs["opt"].measured_s
    predicted = runs["planner"].estimated_s - runs["opt"].estimated_s
    assert saved == pytest.approx(predicted, abs=0.2)


def test_a_recording_of_another_program_is_refused(tmp_path):
    job = nc.read(DATA / "run-planner.ngc", rotary=M.rotary_names)
    with pytest.raises(InputError, match="moves recorded, the program has 150 holes"):
        compare_run(job, M, DATA / "kins-xyzac.csv.gz")
    assert len(recorded_moves(DATA / "run-opt.csv.gz")) == 151


@pytest.mark.skipif(shutil.which("linuxcnc") is None or not Path("/usr/bin/python3").exists(),
                    reason="LinuxCNC (Debian's linuxcnc-uspace) not installed")  # fmt: skip
def test_live_whole_program(tmp_path, capsys):
    """A fresh 30-hole program, run by LinuxCNC itself, against the estimate."""
    from holeseq.cli import main

    full = tmp_path / "full.ngc"
    assert main(["sample", "panel", "-n", "30", "--seed", "9", "-o", str(full)]) == 0
    prog = tmp_path / "p.ngc"
    prog.write_text("".join(ln for ln in full.read_text().splitlines(True)
                            if "retract over the clamp" not in ln))  # fmt: skip
    r = subprocess.run(["/usr/bin/python3", str(TOOLS / "record.py"), "--program", str(prog),
                        "--name", "live", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    run = compare_run(nc.read(prog, rotary=M.rotary_names), M, tmp_path / "live.csv.gz")
    assert abs(run.error_pct) < 0.5
