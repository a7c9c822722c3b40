"""Helpers shared by the test modules (test modules never import each other)."""

from __future__ import annotations

import csv
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import ruckig

from holeseq import Machine
from holeseq.cli import main
from holeseq.fixtures.tsplib import euc2d_matrix, read_tsplib

DATA = Path(__file__).parent / "data"
# tests/data/bracket.mpf fires with a subprogram, a cycle of its own and a CALL besides M64/G4
BRACKET_FIRING = ("G4", "M64", "M65", "H", "L100", "FIRE_HOLE", "PULSE")
TSPLIB = DATA / "tsplib"
with open(TSPLIB / "optimal.csv", newline="") as _f:
    OPTIMA = {r["name"]: int(r["optimal_length"]) for r in csv.DictReader(_f)}


def tsplib_matrix(name: str) -> np.ndarray:
    """TSPLIB-rounded distances of the repository's copy of instance ``name``, (n, n)."""
    return euc2d_matrix(read_tsplib(TSPLIB / f"{name}.tsp")[1])


def machine(offsets: dict | None = None, c_modulo: bool = True) -> Machine:
    """The packaged default machine, with other offsets or a limited C axis."""
    data = tomllib.loads(resources.files("holeseq").joinpath("data/default.toml").read_text())
    if offsets:
        data["offsets"] = offsets
    if not c_modulo:  # a C axis with a travel of two turns
        data["axes"]["C"].update(modulo=False, min=-360.0, max=360.0)
    return Machine.from_dict(data)


M_OFF = machine(dict(dx=3.0, dy=-2.0, dz=50.0, df=10.0, dc=20.0))


def random_moves(n, seed, spread=30.0):
    """Hole pairs like a drilled part's: nearby and far, tilted one way."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        p0 = np.r_[rng.uniform(-80, 80, 2), rng.uniform(-10, 10), rng.uniform(5, 70),
                   rng.uniform(-180, 180)]  # fmt: skip
        scale = spread * 10 ** rng.uniform(-2, 0.5)
        p1 = p0 + np.r_[rng.normal(0, scale, 3), rng.normal(0, scale, 2)]
        p1[3] = np.clip(p1[3], 1.0, 110.0)
        out.append((p0, p1))
    return out


def ruckig_duration(L, V, A, J, dofs=1):
    """Ruckig's minimum rest-to-rest duration [s] (the reference s-curve)."""
    L, V, A, J = (np.broadcast_to(np.atleast_1d(x), (dofs,)) for x in (L, V, A, J))
    inp = ruckig.InputParameter(dofs)
    inp.current_position = [0.0] * dofs
    inp.target_position = list(map(float, L))
    inp.max_velocity = list(map(float, V))
    inp.max_acceleration = list(map(float, A))
    inp.max_jerk = list(map(float, J))
    traj = ruckig.Trajectory(dofs)
    assert ruckig.Ruckig(dofs).calculate(inp, traj) == ruckig.Result.Working
    return traj.duration


def run(capsys, *args):
    """The holeseq command with ``args`` (anything str() takes): (exit code, stdout, stderr)."""
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    return code, out.out, out.err
