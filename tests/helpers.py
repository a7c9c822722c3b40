"""Helpers shared by the test modules (test modules never import each other)."""

from __future__ import annotations

import csv
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np
import ruckig

from holeseq import Machine, MachineFileError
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


EXAMPLES = Path(__file__).parents[1] / "examples"


def nutating() -> Machine:
    """A table-table machine whose tilting axis is 45 deg off the vertical (a nutating table):
    not orthogonal, so it reaches only a cone of tool directions."""
    data = tomllib.loads((EXAMPLES / "machine-ac-trunnion.toml").read_text())
    data["rotary"][0].update(axis="B", direction=[0.0, 1.0, 1.0], point=[0.0, 0.0, 80.0])
    data["axes"]["B"] = {**data["axes"].pop("A"), "min": -200.0, "max": 200.0}
    return Machine.from_dict(data)


def kind_machines() -> dict[str, Machine]:
    """One machine of every kind: the named ones (the thesis', LinuxCNC's three) and the
    examples' generic ones, and a nutating table."""
    lcnc = {"x_offset": 20.0, "y_offset": -7.0, "z_offset": 15.0, "tool_offset": 3.0,
            "x_rot_point": 5.0, "y_rot_point": -3.0, "z_rot_point": 2.0}  # fmt: skip
    base = tomllib.loads((EXAMPLES / "machine.toml").read_text())
    out = {"thesis": M_OFF}
    for kind, names, rot in (
        ("xyzbc-trt", XYZBC_NAMES, "BC"),
        ("xyzac-trt", XYZAC_NAMES, "AC"),
        ("5axiskins", ("pivot_length",), "BC"),
    ):
        d = {**base, "kinematics": kind, "name": kind}
        d["offsets"] = {k: lcnc.get(k, 180.0) for k in names}
        d["axes"] = {**base["axes"]}
        if rot == "AC":
            d["axes"]["A"] = d["axes"].pop("B")
        out[kind] = Machine.from_dict(d)
    for f in ("ac-trunnion", "head-head", "head-table"):
        out[f] = Machine.from_toml(EXAMPLES / f"machine-{f}.toml")
    out["nutating"] = nutating()
    return out


XYZBC_NAMES = ("x_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")
XYZAC_NAMES = ("y_offset", "z_offset", "tool_offset", "x_rot_point", "y_rot_point", "z_rot_point")


def machine_moves(m: Machine, n: int, seed: int, spread: float = 30.0):
    """Hole pairs on machine ``m``: rotary positions inside its travel (a modulo axis within
    a turn), the second pose near the first or far, as a drilled part's."""
    rng = np.random.default_rng(seed)
    lo = np.array([-180.0 if t is None else t[0] for t in m.rotary_travel])
    hi = np.array([180.0 if t is None else t[1] for t in m.rotary_travel])
    lo, hi = np.maximum(lo, -170.0), np.minimum(hi, 170.0)
    out = []
    for _ in range(n):
        r0 = rng.uniform(lo, hi)
        p0 = np.r_[rng.uniform(-60, 60, 2), rng.uniform(-10, 10), r0]
        scale = spread * 10 ** rng.uniform(-2, 0.5)
        p1 = p0 + np.r_[rng.normal(0, scale, 3), rng.normal(0, scale, 2)]
        p1[3:] = np.clip(p1[3:], lo, hi)
        out.append((p0, p1))
    return out


def shuffled_within_groups(prog, seed):
    """A random order of ``prog``'s holes that keeps its groups and their pinned last holes
    (`Program.pinned_last`)."""
    import random

    rng = random.Random(seed)
    order = []
    for k, g in enumerate(prog.groups):
        members = g.tolist()
        last = members.pop() if k in prog.pinned_last else None
        rng.shuffle(members)
        order += members + ([] if last is None else [last])
    return order


def random_chain_machines(n: int, seed: int) -> list[Machine]:
    """Machines of random chains: any of the three kinds, lines in random or coordinate
    directions through random points, a random beam now and then."""
    rng = np.random.default_rng(seed)
    base = tomllib.loads((EXAMPLES / "machine-ac-trunnion.toml").read_text())
    out = []
    while len(out) < n:
        kind = ["table-table", "table-head", "head-head"][rng.integers(3)]
        ws = []
        for _ in range(2):
            w = rng.normal(size=3)
            if rng.random() < 0.5:
                w = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0])
            ws.append((w / np.linalg.norm(w)).tolist())
        tool = rng.normal(size=3).tolist() if rng.random() < 0.3 else [0.0, 0.0, 1.0]
        d = {**base, "work": {"origin": (rng.normal(size=3) * 30).tolist()},
             "tool": {"direction": tool}, "axes": {**base["axes"]}}  # fmt: skip
        d["rotary"] = [{"axis": a, "carrier": c, "direction": w, "point": (rng.normal(size=3) * 50).tolist()}
                       for a, c, w in zip("AC", kind.split("-"), ws, strict=True)]  # fmt: skip
        d["axes"]["A"] = {**base["axes"]["A"], "min": -200.0, "max": 200.0}
        try:
            out.append(Machine.from_dict(d))
        except MachineFileError:
            continue  # parallel lines, a beam along the inner line: refused, as it should be
    return out


def vector_dome(n: int, seed: int, approach: str = "A3=0 B3=0 C3=1") -> str:
    """``n`` holes on a spherical cap programmed by tool vectors (the control chooses the
    rotary positions), beams along the normals."""
    rng = np.random.default_rng(seed)
    lines = ["TRAORI", "ORIWKS", f"G0 X0 Y0 Z60 {approach}"]
    for _ in range(n):
        th, ph = np.radians(rng.uniform(10, 45)), rng.uniform(-np.pi, np.pi)
        d = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        x, y, z = 100.0 * d - [0.0, 0.0, 100.0]
        lines += [f"G0 X{x:.3f} Y{y:.3f} Z{z:.3f} A3={d[0]:.6f} B3={d[1]:.6f} C3={d[2]:.6f}",
                  "M64", "G4 F0.1", "M65"]  # fmt: skip
    return "\n".join([*lines, "G0 Z60", "M30", ""])


def spy_background_finish(monkeypatch) -> list[np.ndarray]:
    """Record every order `BackgroundBest.finish` returns (the list filled as they come)."""
    from holeseq.sequencing import heuristics

    finished: list[np.ndarray] = []
    finish = heuristics.BackgroundBest.finish

    def spy(self):
        finished.append(finish(self).copy())
        return finished[-1]

    monkeypatch.setattr(heuristics.BackgroundBest, "finish", spy)
    return finished
