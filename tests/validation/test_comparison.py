"""Validation and calibration: synthetic traces come back right; LinuxCNC's within 2 ms."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from holeseq import Machine
from holeseq.cli import main
from holeseq.machine import read_ini
from holeseq.machine.controllers import CONTROLLERS, controller_model, g00_machine
from holeseq.validation.calibration import calibrate
from holeseq.validation.comparison import validate
from holeseq.validation.trace import read_trace, simulate_trace

from ..helpers import EXAMPLES, machine_moves

DATA = Path(__file__).parents[1] / "data" / "linuxcnc"
INI = Path(__file__).parents[2] / "tools" / "linuxcnc" / "holeseq-xyzbc.ini"
M = Machine.default()


def poses(n, seed=0, span=40.0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-span, span, (n, 3)), rng.uniform(10, 50, n),
                            rng.uniform(-90, 90, n)])  # fmt: skip


@pytest.mark.parametrize(("period", "noise"), [(0.002, 0.0), (0.004, 1e-3)])
def test_own_trajectories_come_back_with_near_zero_error(period, noise):
    tr = simulate_trace(M, poses(25), "s3", period=period, noise=noise, seed=1)
    v = validate(M, tr, {"s3": {"strategy": "s3"}, "s1": {"strategy": "s1", "path": "joint"}})
    assert len(v.moves) == 24 and v.noise_corrected == (noise > 0)
    tab = v.table()
    assert abs(tab["s3"]["all"]["mean_ms"]) < 0.5 * period * 1e3
    assert tab["s3"]["all"]["std_ms"] < period * 1e3
    assert tab["s1"]["all"]["mean_ms"] < -10  # the joint-space bound is not the controller
    assert set(tab["s3"]) == {"all", "slowest", "median", "fastest"}


def test_matured_early_moves_are_flagged_not_hidden():
    # an s2 move that stops short of every limit: slow it down, it reaches none
    slow = M.with_limits(**{a: {"max_velocity": M.axes[a].max_velocity * 3,
                                "max_acceleration": M.axes[a].max_acceleration * 3}
                            for a in "XYZBC"})  # fmt: skip
    P = poses(6, 2)
    tr = simulate_trace(M, P, "s3", period=0.002)
    v = validate(slow, tr, {"s3": {"strategy": "s3"}})
    assert v.matured.all() and len(v.summary()["matured_early"]) == 5
    assert v.measured.size == 5  # kept in the table


@pytest.mark.parametrize("mode", ["G61", "G64"])
def test_linuxcnc_traces_within_2_ms(mode):
    m = read_ini(INI)
    v = validate(m, read_trace(DATA / f"trace-{mode}.csv.gz"))
    assert len(v.moves) == 16
    err = v.error[f"linuxcnc-{mode}"]
    assert np.abs(err).max() <= 0.002
    other = "G64" if mode == "G61" else "G61"
    assert np.abs(v.error[f"linuxcnc-{other}"]).mean() > 0.05  # the blend mode matters


def test_linuxcnc_maturity_on_world_limits():
    """LinuxCNC's G0 keeps the world (workpiece x y z b c) limits, and its joints run past
    their own: every G61 move of the trace reaches a world limit, so none matured early
    (measured on the joints against the world limits, moves 11 and 12 seemed to)."""
    m = read_ini(INI)
    v = validate(m, read_trace(DATA / "trace-G61.csv.gz"), {"s1": {"strategy": "s1"}})
    assert not v.matured.any()


# the file's limits against the truth: (velocity, acceleration, jerk) factors per axis X..C
ALIKE = [(1.4, 0.7, 2.0)] * 5
# per axis, as a file gets them wrong (before the family fit, the start at the trace's peaks
# and the compass search, this one came back 26 +- 291 ms per move)
APART = [(1.38, 0.8, 1.69), (1.59, 0.6, 1.0), (1.06, 1.3, 1.57), (1.3, 1.6, 1.94),
         (1.24, 0.6, 0.82)]  # fmt: skip
KEYS = ("max_velocity", "max_acceleration", "max_jerk")


@pytest.mark.parametrize("factors", [ALIKE, APART], ids=["alike", "apart"])
def test_calibrate_recovers_the_limits(factors):
    P = poses(40)
    tr = simulate_trace(M, P, "s3", period=0.004, noise=1e-4, seed=1)
    wrong = M.with_limits(**{a: {k: getattr(M.axes[a], k) * f for k, f in zip(KEYS, fa, strict=True)}
                             for a, fa in zip("XYZBC", factors, strict=True)})  # fmt: skip
    cal = calibrate(wrong, tr, "sinumerik-traori")
    s = cal.summary()
    assert abs(s["before"]["mean_ms"]) > 50
    # near zero: within half the 4 ms sampling period, spread about one period
    assert abs(s["after"]["mean_ms"]) < 1.0 and s["after"]["std_ms"] < 2.5
    for name, p in cal.parameters.items():
        a, k = name.split(".")
        truth = getattr(M.axes[a], k)
        if p.determined:  # back within its stated uncertainty
            assert abs(np.log(p.fitted / truth)) <= 3 * p.uncertainty + 0.01, name
        else:  # durations cannot tell it: as given
            assert p.fitted == p.start, name
    # the limits these moves run into are determined
    for name in ("X.max_velocity", "Y.max_velocity", "Z.max_velocity", "X.max_jerk",
                 "Y.max_jerk"):  # fmt: skip
        assert cal.parameters[name].determined, name
    # and the ones never reached stay where the file had them
    assert not cal.parameters["B.max_velocity"].determined
    assert cal.machine.axes["B"].max_velocity == pytest.approx(wrong.axes["B"].max_velocity)


def test_calibrate_g00_factors():
    P = poses(25, 4)
    truth = Machine.from_dict({**_dict(M), "controller": {"g00_accel_factor": 0.6,
                                                          "g00_jerk_factor": 0.5}})  # fmt: skip
    tr = simulate_trace(g00_machine(truth), P, "s3", period=0.002, seed=2)
    cal = calibrate(M, tr, "sinumerik-traori", fit="factors")
    assert cal.machine.controller["g00_accel_factor"] == pytest.approx(0.6, rel=0.05)
    assert cal.machine.controller["g00_jerk_factor"] == pytest.approx(0.5, rel=0.05)
    with pytest.raises(ValueError, match="controller 'linuxcnc' has no G00 factors to fit"):
        calibrate(M, tr, "linuxcnc", fit="factors")


def test_calibrate_linuxcnc_world_limits():
    m = read_ini(INI)
    tr = read_trace(DATA / "trace-G61.csv.gz")
    w = np.array(m.controller["world"])
    wrong = Machine.from_dict(
        {**_dict(m), "controller": {**m.controller, "world": _world(w * 1.3)}}
    )
    cal = calibrate(wrong, tr, "linuxcnc", blend="G61")
    assert abs(cal.summary()["after"]["mean_ms"]) < 1.0
    fitted = np.array(cal.machine.controller["world"])
    # the limits the moves ran into come back (B and C velocity, every acceleration seen)
    assert fitted[0, 3:] == pytest.approx(w[0, 3:], rel=0.01)


def _dict(m):
    import tomllib

    return tomllib.loads(m.to_toml())


def _world(w):
    return {a: {"max_velocity": float(w[0, i]), "max_acceleration": float(w[1, i])}
            for i, a in enumerate("XYZBC")}  # fmt: skip


def test_controllers():
    assert set(CONTROLLERS) == {"sinumerik-traori", "sinumerik-rtliof", "linuxcnc", "time-optimal"}
    m = Machine.from_dict({**_dict(M), "controller": {"g00_accel_factor": 0.5}})
    cm = controller_model("sinumerik-traori", m, "tcp-axes-linear")
    assert (cm.strategy, cm.path) == ("s3", "tcp-axes-linear")
    assert cm.machine.axes["X"].max_acceleration == 250.0
    assert cm.machine.axes["X"].max_jerk == 5000.0
    cm = controller_model("time-optimal", m)
    assert (cm.strategy, cm.path) == ("s4", "tcp-great-circle") and cm.machine is m  # no G00
    cm = controller_model("linuxcnc", m, blend="G61")
    assert (cm.strategy, cm.path, cm.options) == ("linuxcnc", "tcp-axes-linear", {"blend": "G61"})
    with pytest.raises(ValueError, match="unknown controller 'fanuc'"):
        controller_model("fanuc", m)


def test_cli_validate_and_calibrate(capsys, tmp_path):
    js, rep, out = tmp_path / "v.json", tmp_path / "v.html", tmp_path / "fit.toml"
    code = main(["validate", "--machine", str(INI), "--trace", str(DATA / "trace-G61.csv.gz"),
                 "--models", "s3,linuxcnc-G61", "--json", str(js), "--report", str(rep)])  # fmt: skip
    o = capsys.readouterr()
    assert code == 0, o.err
    assert "linuxcnc-G61" in o.out and "16 moves" in o.out
    s = json.loads(js.read_text())
    assert set(s["table"]) == {"s3", "linuxcnc-G61"} and s["moves"] == 16
    assert "<img" in rep.read_text() and "Table 4.2" in rep.read_text()
    code = main(["calibrate", "--machine", str(INI), "--trace", str(DATA / "trace-G61.csv.gz"),
                 "--controller", "linuxcnc", "--blend", "G61", "-o", str(out)])  # fmt: skip
    o = capsys.readouterr()
    assert code == 0, o.err
    assert Machine.from_toml(out).kinematics == "xyzbc-trt"
    mf = tmp_path / "m.toml"
    mf.write_text(M.to_toml())
    before = mf.read_text()
    code = main(["calibrate", "--machine", str(mf), "--trace", str(DATA / "trace-G61.csv.gz"),
                 "-o", str(mf)])  # fmt: skip
    assert code == 2 and "refusing to overwrite the machine file" in capsys.readouterr().err
    assert mf.read_text() == before
    # a read-only output is replaced only with --force
    out.chmod(0o444)
    args = ["calibrate", "--machine", str(INI), "--trace", str(DATA / "trace-G61.csv.gz"),
            "--controller", "linuxcnc", "--blend", "G61", "-o", str(out)]  # fmt: skip
    assert main(args) == 2 and "is read-only" in capsys.readouterr().err
    assert main([*args, "--force"]) == 0 and (out.stat().st_mode & 0o777) == 0o444
    capsys.readouterr()
    code = main(["validate", "--trace", str(DATA / "trace-G61.csv.gz"), "--models", "s9"])
    assert code == 2 and "unknown model 's9'" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["ac-trunnion", "head-head", "head-table"])
def test_validate_and_calibrate_on_any_machine(kind):
    """A trace of the machine's own s3 moves, in its axis order, comes back with near-zero
    error; calibrating limits made wrong by 30 % brings the error down."""
    m = Machine.from_toml(EXAMPLES / f"machine-{kind}.toml")
    P = np.array([p for pair in machine_moves(m, 8, seed=2, spread=10.0) for p in pair])
    tr = simulate_trace(m, P, "s3", period=0.002, seed=1)
    v = validate(m, tr, {"s3": {"strategy": "s3"}})
    assert len(v.moves) == len(P) - 1
    tab = v.table()["s3"]["all"]  # within the sampling period, as on the thesis' machine
    assert abs(tab["mean_ms"]) < 1.0 and tab["std_ms"] < 2.0
    wrong = m.with_limits(**{a: {"max_velocity": m.axes[a].max_velocity * 1.3}
                             for a in m.axis_names})  # fmt: skip
    cal = calibrate(wrong, tr, "sinumerik-traori")
    s = cal.summary()
    assert abs(s["after"]["mean_ms"]) < abs(s["before"]["mean_ms"])
