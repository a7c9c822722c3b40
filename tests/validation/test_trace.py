"""Traces: reading real formats, splitting into moves, timing them without bias."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from holeseq import InputError, Machine, travel_time
from holeseq.validation.trace import read_trace, simulate_trace, split_moves

DATA = Path(__file__).parents[1] / "data" / "linuxcnc"
M = Machine.default()


def poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-40, 40, (n, 3)), rng.uniform(10, 50, n),
                            rng.uniform(-90, 90, n)])  # fmt: skip


@pytest.mark.parametrize(("period", "noise"), [(0.002, 0.0), (0.004, 0.0), (0.002, 1e-4)])
def test_split_recovers_the_moves(period, noise):
    P = poses(15)
    tr = simulate_trace(M, P, "s3", period=period, noise=noise, seed=3)
    mv = split_moves(tr)
    assert len(mv) == 14
    for k, m in enumerate(mv):
        assert np.allclose(m.q0, M.to_machine(P[k]), atol=max(5 * noise, 1e-9))
        assert np.allclose(m.q1, M.to_machine(P[k + 1]), atol=max(5 * noise, 1e-9))
    if noise == 0.0:
        T = np.array([travel_time(M, P[k], P[k + 1], "s3") for k in range(14)])
        err = np.array([m.duration for m in mv]) - T
        assert np.all(np.abs(err) <= period + 1e-9)  # one sample period at most
        assert abs(err.mean()) < 0.5 * period  # and no bias


def test_noise_estimate_and_a_slow_stretch_is_not_a_rest():
    tr = simulate_trace(M, poses(6, 1), "s3", period=0.004, noise=1e-3, seed=2)
    from holeseq.validation.trace import position_noise

    assert np.allclose(position_noise(tr.q), 1e-3, rtol=0.15)
    assert len(split_moves(tr)) == 5


def test_read_formats(tmp_path):
    tr = read_trace(DATA / "trace-G61.csv.gz")
    assert tr.period == pytest.approx(0.001) and tr.q.shape[1] == 5
    # halsampler -t style: sample number, then the columns; no header
    with gzip.open(DATA / "trace-G61.csv.gz", "rt") as f:
        rows = [ln.split(",") for ln in f.read().splitlines()[1:200]]
    hal = tmp_path / "hal.txt"
    hal.write_text("\n".join(f"{int(float(r[0]) * 1000)} " + " ".join(r[1:6]) for r in rows))
    h = read_trace(hal, columns="0,1,2,3,4,5", units="ms")
    assert np.allclose(h.t, tr.t[:199]) and np.allclose(h.q, tr.q[:199])
    # units: metres and radians
    csv = tmp_path / "si.csv"
    csv.write_text(
        "time,X,Y,Z,B,C\n0,0.001,0,0,0.5,1\n0.01,0.002,0,0,0.5,1\n0.02,0.003,0,0,0.5,1\n"
    )
    s = read_trace(csv, units="m,rad")
    assert s.q[0, 0] == pytest.approx(1.0) and s.q[0, 3] == pytest.approx(np.degrees(0.5))


@pytest.mark.parametrize(
    ("text", "kw", "match"),
    [
        ("t,X,Y,Z,B\n0,1,2,3,4\n", {}, r"no a column C in the header t, X, Y, Z, B; say which with --columns"),
        ("t,X,Y,Z,B,C\n0,1,2,3,4,5\n0.1,1,2,x,4,5\n0.2,1,2,3,4,5\n", {}, r"bad\.csv:3: Z = 'x' is not a number"),
        ("t,X,Y,Z,B,C\n0,1,2,3,4,5\n0,1,2,3,4,5\n0.2,1,2,3,4,5\n", {}, r"bad\.csv:3: time does not increase"),
        ("1 2 3 4 5 6\n", {}, r"no a time column"),
        ("t,X,Y,Z,B,C\n0,1,2,3,4,5\n", {"units": "furlong"}, r"--units: unknown unit 'furlong'"),
        ("t,X,Y,Z,B,C\n0,1,2,3,4,5\n", {"columns": "t,X"}, r"--columns 't,X': give six columns"),
    ],
)  # fmt: skip
def test_read_errors(tmp_path, text, kw, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        read_trace(f, **kw)
