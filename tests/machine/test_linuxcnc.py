"""LinuxCNC: INI files, the xyzbc-trt kinematics, and the G0 model against recorded traces."""

from __future__ import annotations

import gzip
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq import Machine, MachineFileError, travel_time
from holeseq.machine import read_ini
from holeseq.machine.kinematics import named_chain, to_machine_k, to_workpiece_k
from holeseq.motion.linuxcnc import joint_excess

DATA = Path(__file__).parents[1] / "data" / "linuxcnc"
INI = Path(__file__).parents[2] / "tools" / "linuxcnc" / "holeseq-xyzbc.ini"
RECORDER = Path(__file__).parents[2] / "tools" / "linuxcnc" / "record.py"


def load(mode: str):
    with gzip.open(DATA / f"trace-{mode}.csv.gz", "rt") as f:
        d = np.genfromtxt(f, delimiter=",", names=True)
    return (
        d["t_s"],
        np.column_stack([d[k] for k in "XYZBC"]),
        np.column_stack([d[k] for k in "xyzbc"]),
    )


def moves(J):
    """(last sample at rest, first sample at the goal) of every move."""
    mv = np.r_[False, np.any(J[1:] != J[:-1], axis=1)]
    idx = np.flatnonzero(mv)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    return [(r[0] - 1, r[-1]) for r in runs]


def test_ini_reader():
    m = read_ini(INI)
    assert m.kinematics == "xyzbc-trt"
    assert m.offsets == {"x_offset": 20.0, "z_offset": 15.0, "tool_offset": 0.0,
                         "x_rot_point": 5.0, "y_rot_point": -3.0, "z_rot_point": 2.0}  # fmt: skip
    assert m.controller["servo_period"] == pytest.approx(0.001)
    assert m.controller["world"][0] == [50.0, 60.0, 30.0, 90.0, 180.0]
    assert m.axes["Z"].max_velocity == 30.0 and m.axes["B"].min == -120.0
    # the machine file round-trips, the second kinematics kind and the controller included
    assert Machine.from_dict(__import__("tomllib").loads(m.to_toml())) == m


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("KINEMATICS = xyzbc-trt-kins", "KINEMATICS = trivkins", "trivkins.: supported are xyzbc-trt-kins, xyzac-trt-kins, 5axiskins"),
        ("MAX_VELOCITY = 30\n", "MAX_VELOCITY = fast\n", r"\[AXIS_Z\] MAX_VELOCITY = 'fast' is not a number"),
        ("[JOINT_2]\nTYPE = LINEAR\nHOME = 0\nMAX_VELOCITY = 30\n", "[JOINT_2]\nTYPE = LINEAR\nHOME = 0\n",
         r"missing \[JOINT_2\] MAX_VELOCITY"),
    ],
)  # fmt: skip
def test_ini_errors(tmp_path, old, new, match):
    text = INI.read_text()
    assert old in text
    bad = tmp_path / "bad.ini"
    bad.write_text(text.replace(old, new, 1))
    with pytest.raises(MachineFileError, match=match):
        read_ini(bad)


def test_kinematics_against_linuxcnc():
    """LinuxCNC's own joint and world positions at rest: our xyzbc-trt kinematics to 1e-5."""
    m = read_ini(INI)
    for mode in ("G61", "G64"):
        _, J, W = load(mode)
        busy = np.r_[False, np.any(J[1:] != J[:-1], axis=1) | np.any(W[1:] != W[:-1], axis=1)]
        rest = np.convolve(busy.astype(float), np.ones(7), "same") == 0
        pose = W  # TCP mode: the world coordinates are the pose (tool tip, rotary axes)
        assert np.abs(m.to_machine(pose[rest]) - J[rest]).max() < 1e-5
        assert np.abs(m.to_workpiece(J[rest]) - pose[rest]).max() < 1e-5


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(-50, 50), min_size=6, max_size=6),
       st.lists(st.floats(-100, 100), min_size=3, max_size=3), st.floats(-80, 80), st.floats(-400, 400))  # fmt: skip
def test_kinematic_vector_round_trip(offs, xyz, b, c):
    names = ("x_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")
    K = named_chain("xyzbc-trt", dict(zip(names, offs, strict=True))).vector()
    p = np.array([*xyz, b, c])
    assert np.allclose(to_workpiece_k(to_machine_k(p, K), K), p, atol=1e-9)


def test_general_chain_is_eq_3_8():
    """The thesis' machine as a configuration of the general chain equals eq. (3.8) written
    out: [X, Y, Z] = R(b, c) [x, y, z + dc] + [dx, dy, dz - df]."""
    rng = np.random.default_rng(0)
    off = dict(dx=1.0, dy=2.0, dz=150.0, df=20.0, dc=35.0)
    p = np.column_stack(
        [rng.normal(size=(40, 3)) * 30, rng.uniform(-90, 90, 40), rng.uniform(-180, 180, 40)]
    )
    K = named_chain("table-tilting-rotary", off).vector()
    for row, q in zip(p, to_machine_k(p, K), strict=True):
        b, c = np.radians(row[3:])
        cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
        R = np.array([[cb * cc, cb * sc, -sb], [-sc, cc, 0.0], [sb * cc, sb * sc, cb]])
        xyz = R @ (row[:3] + np.array([0, 0, off["dc"]])) + [
            off["dx"],
            off["dy"],
            off["dz"] - off["df"],
        ]
        assert np.allclose(q, [*xyz, *row[3:]], atol=1e-12)


def test_linuxcnc_model_by_hand():
    m = read_ini(INI)
    p0 = np.zeros(5)
    # X alone 100 mm at 50 mm/s, 500 mm/s^2: 2 s + 0.1 s, and one servo cycle
    assert travel_time(m, p0, [100, 0, 0, 0, 0], "linuxcnc", blend="G61") == pytest.approx(2.101)
    # G64: half the acceleration, 2 s + 0.2 s
    assert travel_time(m, p0, [100, 0, 0, 0, 0], "linuxcnc") == pytest.approx(2.201)
    # short: no cruise, 2 sqrt(L / a) = 2 sqrt(0.5 / 500), rounded up to whole cycles
    assert travel_time(m, p0, [0.5, 0, 0, 0, 0], "linuxcnc", blend="G61") == pytest.approx(0.065)
    with pytest.raises(ValueError, match="unknown blend 'G65'"):
        travel_time(m, p0, [1, 0, 0, 0, 0], "linuxcnc", blend="G65")


@pytest.mark.parametrize("mode", ["G61", "G64"])
def test_recorded_traces_within_2_ms(mode):
    """The linuxcnc model against LinuxCNC 2.9's own moves: every one within 2 ms (measured:
    all within one servo cycle), and the joints it overdrives are the ones we warn about."""
    m = read_ini(INI)
    t, J, _ = load(mode)
    ms = moves(J)
    assert len(ms) == 16
    overdriven = 0
    for a, b in ms:
        p0, p1 = m.to_workpiece(J[a]), m.to_workpiece(J[b])
        # the last sample at rest and the first at the goal, less one cycle (midway, trace)
        assert (
            abs((t[b] - t[a] - 0.001) - travel_time(m, p0, p1, "linuxcnc", blend=mode))
            <= 0.002 + 1e-9
        )
        seen = np.abs(np.diff(J[a : b + 1], axis=0)).max(axis=0) / 0.001 / m.max_velocity
        ex = joint_excess(m, p0, p1, mode)
        for i, ax in enumerate("XYZBC"):
            if seen[i] > 1.02:
                assert ax in ex and ex[ax]["velocity"] == pytest.approx(seen[i], rel=0.03)
            if ax in ex and ex[ax]["velocity"] > 1.02:
                assert seen[i] == pytest.approx(ex[ax]["velocity"], rel=0.03)
        overdriven += bool(ex)
    assert overdriven >= 5  # the data does show LinuxCNC overdriving joints


@pytest.mark.skipif(shutil.which("linuxcnc") is None or not Path("/usr/bin/python3").exists(),
                    reason="LinuxCNC (Debian's linuxcnc-uspace) not installed")  # fmt: skip
def test_live_linuxcnc(tmp_path):
    """Record a few fresh moves from LinuxCNC itself and check the model on them."""
    r = subprocess.run(["/usr/bin/python3", str(RECORDER), "--out", str(tmp_path), "--moves", "4",
                        "--seed", "7", "--modes", "G61"], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    with gzip.open(tmp_path / "trace-G61.csv.gz", "rt") as f:
        d = np.genfromtxt(f, delimiter=",", names=True)
    t, J = d["t_s"], np.column_stack([d[k] for k in "XYZBC"])
    m = read_ini(INI)
    ms = moves(J)
    assert len(ms) == 4
    for a, b in ms:
        T = travel_time(m, m.to_workpiece(J[a]), m.to_workpiece(J[b]), "linuxcnc", blend="G61")
        assert abs((t[b] - t[a] - 0.001) - T) <= 0.002 + 1e-9


def test_estimate_warns_about_overdriven_joints(tmp_path, capsys):
    """A program run by LinuxCNC: estimate with the linuxcnc controller names the moves that
    drive a joint beyond its [JOINT_*] limit (one line on stderr, all of them in JSON)."""
    import json

    from holeseq.cli import main

    prog = tmp_path / "p.mpf"
    # machine positions of the first recorded moves (no TRAORI: the words are the axes)
    prog.write_text(
        "G0 X0 Y0 Z0 B0 C0\nG4 F0.2\nG0 X-2.311 Y3.648 Z10.648 B31.315 C-43.339\n"
        "G4 F0.2\nG0 X-5.806 Y-0.338 Z18.289 B31.474 C-19.661\nG4 F0.2\nM30\n"
    )
    code = main(
        ["estimate", str(prog), "--machine", str(INI), "--controller", "linuxcnc", "--json"]
    )
    out = capsys.readouterr()
    assert code == 0, out.err
    d = json.loads(out.out)
    assert d["strategy"] == "linuxcnc" and d["controller"] == "linuxcnc"
    w = d["joint_limit_warnings"]
    assert w["moves"] >= 1 and w["worst_ratio"] > 1.0
    assert "drive a joint beyond its [JOINT_*] limit" in out.err


def test_optimize_bound_is_a_bound_for_linuxcnc(tmp_path):
    """LinuxCNC ignores the joint limits, so a bound built on them is above its true times
    (78 % of a panel's pairs): groups of it are timed exactly, and the bound stays below."""
    from holeseq import nc
    from holeseq.fixtures.sample import PanelSpec, panel_program
    from holeseq.pipeline.optimizer import optimize

    m = read_ini(INI)
    job = nc.parse(panel_program(PanelSpec(holes=300, seed=4)), "p.mpf")
    assert max(len(g) for g in job.groups) > 120  # above the always-exact size
    s = optimize(job, m, controller="linuxcnc", time_limit=2, quiet=True).summary()
    assert s["strategy"] == "linuxcnc"
    assert s["lower_bound_s"] < s["optimized_travel_s"] <= s["original_travel_s"]


def _rest_pairs(name: str):
    """LinuxCNC's own joint and world positions at rest (tools/linuxcnc/record.py --name
    kins-...): columns X Y Z and its two rotary joints, then the world coordinates."""
    with gzip.open(DATA / f"{name}.csv.gz", "rt") as f:
        d = np.genfromtxt(f, delimiter=",", names=True)
    cols = d.dtype.names
    return (
        cols[1:6],
        np.column_stack([d[k] for k in cols[1:6]]),
        np.column_stack([d[k] for k in cols[6:11]]),
    )


@pytest.mark.parametrize(
    ("ini", "data", "kind", "offsets"),
    [
        ("holeseq-xyzac.ini", "kins-xyzac", "xyzac-trt",
         {"y_offset": 12.0, "z_offset": 15.0, "tool_offset": 0.0, "x_rot_point": 5.0,
          "y_rot_point": -3.0, "z_rot_point": 2.0}),
        ("holeseq-5axis.ini", "kins-5axis", "5axiskins", {"pivot_length": 150.0}),
    ],
)  # fmt: skip
def test_other_kinematics_against_linuxcnc(ini, data, kind, offsets):
    """xyzac-trt-kins (an A/C table) and 5axiskins (a B/C head): our chain of each, read from
    the INI, gives LinuxCNC's joints from its world positions and back, to the sampler's
    printed digits."""
    m = read_ini(INI.parent / ini)
    assert m.kinematics == kind and m.offsets == offsets
    letters, J, W = _rest_pairs(data)
    order = [letters.index(a) for a in m.axis_names]  # the machine's arrays in its order
    J, W = J[:, order], W[:, order]
    assert len(J) >= 30 and np.ptp(W[:, 3:], axis=0).min() > 60.0  # the rotary axes did turn
    assert np.abs(m.to_machine(W) - J).max() < 2e-6
    assert np.abs(m.to_workpiece(J) - W).max() < 2e-6
    # the head swings the tool tip: the joints are not the world coordinates
    assert np.abs(J[:, :3] - W[:, :3]).max() > 20.0
    assert Machine.from_dict(__import__("tomllib").loads(m.to_toml())) == m


@pytest.mark.skipif(shutil.which("linuxcnc") is None or not Path("/usr/bin/python3").exists(),
                    reason="LinuxCNC (Debian's linuxcnc-uspace) not installed")  # fmt: skip
@pytest.mark.parametrize("ini", ["holeseq-xyzac.ini", "holeseq-5axis.ini"])
def test_live_linuxcnc_kinematics(tmp_path, ini):
    """Fresh joint and world positions from LinuxCNC itself, on the A/C table and the B/C
    head: our kinematics agree."""
    r = subprocess.run(["/usr/bin/python3", str(RECORDER), "--out", str(tmp_path), "--moves", "4",
                        "--seed", "11", "--modes", "G61", "--ini", ini, "--name", "k"],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stdout + r.stderr
    m = read_ini(INI.parent / ini)
    with gzip.open(tmp_path / "k-G61.csv.gz", "rt") as f:
        d = np.genfromtxt(f, delimiter=",", names=True)
    cols = d.dtype.names
    order = [cols[1:6].index(a) for a in m.axis_names]
    J = np.column_stack([d[k] for k in cols[1:6]])[:, order]
    W = np.column_stack([d[k] for k in cols[6:11]])[:, order]
    busy = np.r_[False, np.any(J[1:] != J[:-1], axis=1) | np.any(W[1:] != W[:-1], axis=1)]
    rest = np.convolve(busy.astype(float), np.ones(7), "same") == 0
    assert rest.sum() > 10
    assert np.abs(m.to_machine(W[rest]) - J[rest]).max() < 2e-6
