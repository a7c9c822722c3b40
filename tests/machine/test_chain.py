"""The general kinematic chain: hand-worked poses of every kind, round trips, the rotary
solutions of a direction, the machine file's generic form and its errors."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq import Machine, MachineFileError, nc
from holeseq.errors import NCError
from holeseq.machine import hole_poses

from ..helpers import EXAMPLES, kind_machines, random_chain_machines

MACHINES = kind_machines()
AC = MACHINES["ac-trunnion"]
HH = MACHINES["head-head"]
HT = MACHINES["head-table"]


def test_ac_trunnion_by_hand():
    # A = 90: the cradle turns the workpiece about X through (0, 0, 50); the origin is at
    # (0, 0, 40): the point p is at (p_x, -(p_z + 40 - 50), 50 + p_y)
    p = np.array([10.0, 20.0, 5.0, 90.0, 0.0])
    np.testing.assert_allclose(AC.to_machine(p), [10.0, 5.0, 70.0, 90.0, 0.0], atol=1e-12)
    # the beam (machine +Z) is the workpiece's +Y there
    np.testing.assert_allclose(AC.tool_direction(p), [0.0, 1.0, 0.0], atol=1e-12)
    # C = 90 alone turns the part about the vertical: (x, y) -> (-y, x)
    p = np.array([10.0, 20.0, 5.0, 0.0, 90.0])
    np.testing.assert_allclose(AC.to_machine(p), [-20.0, 10.0, 45.0, 0.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(AC.tool_direction(p), [0.0, 0.0, 1.0], atol=1e-12)
    # A = 90, C = 90: C first (inner), then A
    p = np.array([10.0, 20.0, 5.0, 90.0, 90.0])
    np.testing.assert_allclose(AC.to_machine(p), [-20.0, 5.0, 60.0, 90.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(AC.tool_direction(p), [1.0, 0.0, 0.0], atol=1e-12)


def test_head_head_by_hand():
    # order C (outer), B; both through the pivot 200 mm above the tip. B = 90: the tip swings
    # to (-200, 0, 200) from where the linear axes stand, the beam points along +X
    p = np.array([10.0, 20.0, 5.0, 0.0, 90.0])
    np.testing.assert_allclose(HH.to_machine(p), [210.0, 20.0, -195.0, 0.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(HH.tool_direction(p), [1.0, 0.0, 0.0], atol=1e-12)
    # C = 90 turns that swing about the vertical: the tip at (0, -200, 200) from L
    p = np.array([10.0, 20.0, 5.0, 90.0, 90.0])
    np.testing.assert_allclose(HH.to_machine(p), [10.0, 220.0, -195.0, 90.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(HH.tool_direction(p), [0.0, 1.0, 0.0], atol=1e-12)


def test_head_table_by_hand():
    # C (table) = 90: the part turns, (x, y) -> (-y, x), origin 30 above the table
    p = np.array([10.0, 20.0, 5.0, 90.0, 0.0])
    np.testing.assert_allclose(HT.to_machine(p), [-20.0, 10.0, 35.0, 90.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(HT.tool_direction(p), [0.0, 0.0, 1.0], atol=1e-12)
    # B (head) = 90: the tip swings to (-180, 0, 180) from L; the beam along +X
    p = np.array([10.0, 20.0, 5.0, 0.0, 90.0])
    np.testing.assert_allclose(HT.to_machine(p), [190.0, 20.0, -145.0, 0.0, 90.0], atol=1e-12)
    np.testing.assert_allclose(HT.tool_direction(p), [1.0, 0.0, 0.0], atol=1e-12)
    # both: the beam +X in the machine is the workpiece's -Y after the table's quarter turn
    p = np.array([10.0, 20.0, 5.0, 90.0, 90.0])
    np.testing.assert_allclose(HT.tool_direction(p), [0.0, -1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("name", list(MACHINES))
@settings(max_examples=40, deadline=None)
@given(xyz=st.lists(st.floats(-300, 300), min_size=3, max_size=3),
       r=st.lists(st.floats(-400, 400), min_size=2, max_size=2))  # fmt: skip
def test_round_trip(name, xyz, r):
    m = MACHINES[name]
    p = np.array([*xyz, *r])
    np.testing.assert_allclose(m.to_workpiece(m.to_machine(p)), p, atol=1e-9)
    q = m.to_machine(p)
    np.testing.assert_allclose(m.to_machine(m.to_workpiece(q)), q, atol=1e-9)


@pytest.mark.parametrize("name", list(MACHINES))
def test_every_rotary_solution_points_the_same_way(name):
    """Every solution of a direction gives that direction, lies in the travel, and the list
    holds both branches (where the machine reaches both)."""
    m = MACHINES[name]
    rng = np.random.default_rng(1)
    branches = 0
    for _ in range(200):
        lo = [-170.0 if t is None else max(t[0], -170.0) for t in m.rotary_travel]
        hi = [170.0 if t is None else min(t[1], 170.0) for t in m.rotary_travel]
        r = rng.uniform(lo, hi)
        v = m.tool_direction(np.r_[0.0, 0.0, 0.0, r])
        near = tuple(r + rng.normal(0, 20, 2))
        sols = m.rotary_for_direction(v, near=near)
        assert sols
        for a, b in sols:
            np.testing.assert_allclose(m.tool_direction([0, 0, 0, a, b]), v, atol=1e-9)
            assert not m.reach_problems([[0, 0, 0, a, b]])
        # nearest first (the sum of the two angle changes)
        d = [abs(a - near[0]) + abs(b - near[1]) for a, b in sols]
        assert d == sorted(d)
        # the programmed one is among them (up to whole turns of a modulo axis)
        assert any(
            all(
                abs((s[k] - r[k] + 180.0) % 360.0 - 180.0) < 1e-6
                and (m.modulo[k] or abs(s[k] - r[k]) < 1e-6)
                for k in range(2)
            )
            for s in sols
        )
        branches += len({round((a + 180) % 360, 6) for a, _ in sols}) > 1
    assert branches > 50


def test_limited_axis_gives_every_turn():
    """The head-head machine's C travels -370..370: a direction at C = 10 is reached at
    C = 10, -350 and 370, and on the other branch at -170 and 190 (B of the other sign)."""
    v = HH.tool_direction([0, 0, 0, 10.0, 40.0])
    sols = HH.rotary_for_direction(v, near=(0.0, 0.0))
    assert sorted(round(a, 9) for a, _ in sols) == [-350.0, -170.0, 10.0, 190.0, 370.0]
    assert {round(b, 9) for _, b in sols} == {40.0, -40.0}
    assert sols[0] == pytest.approx((10.0, 40.0))


def test_pole_keeps_the_undetermined_axis():
    # the thesis' machine: on b = 0 C is undetermined and stays where it was
    m = MACHINES["thesis"]
    assert m.rotary_for_direction([0, 0, 1], near=(0.0, 37.5))[0] == pytest.approx((0.0, 37.5))
    # head-head: the beam vertical, C (outer) stays
    assert HH.rotary_for_direction([0, 0, 1], near=(123.0, 5.0))[0] == pytest.approx((123.0, 0.0))


def test_out_of_reach_is_named():
    # the nutating table reaches a cone of directions only
    m = MACHINES["nutating"]
    with pytest.raises(ValueError, match=r"beyond the reach of rotary axes B, C"):
        m.rotary_for_direction([1.0, 0.0, -1.0])
    with pytest.raises(ValueError, match=r"needs A = .*outside the A travel \[-110, 110\] deg"):
        AC.rotary_for_direction([0.0, 1.0, -1.0])  # a tilt of 135 deg either way


def test_generic_file_round_trip_and_named_kinds_expand():
    for f in ("ac-trunnion", "head-head", "head-table"):
        m = Machine.from_toml(EXAMPLES / f"machine-{f}.toml")
        assert Machine.from_dict(tomllib.loads(m.to_toml())) == m
    # a named kind and its generic form are the same machine
    m = MACHINES["xyzbc-trt"]
    d = {**tomllib.loads(m.to_toml()), "kinematics": "generic", **_generic_tables(m)}
    del d["offsets"]
    g = Machine.from_dict(d)
    p = np.array([12.0, -7.0, 3.0, 33.0, -71.0])
    np.testing.assert_allclose(g.to_machine(p), m.to_machine(p), atol=1e-12)


def _generic_tables(m: Machine) -> dict:
    c = m.chain
    return {
        "work": {"origin": list(c.origin)},
        "rotary": [
            {
                "axis": r.axis,
                "carrier": r.carrier,
                "direction": list(r.direction),
                "point": list(r.point),
            }
            for r in c.rotary
        ],
        "tool": {"direction": list(c.tool)},
    }


def _ac_file() -> dict:
    return tomllib.loads((EXAMPLES / "machine-ac-trunnion.toml").read_text())


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d["rotary"][0].update(direction=[0.0, 0.0, 0.0]),
         r"rotary\[1\]\.direction: \[0.0, 0.0, 0.0\] has zero length"),
        (lambda d: d["rotary"].pop(), r"rotary: a 5-axis machine has two \[\[rotary\]\] axes, got 1"),
        (lambda d: d["rotary"].append(dict(d["rotary"][0])), "two .* axes, got 3"),
        (lambda d: d["rotary"][1].update(axis="A"), r"rotary\[2\]\.axis: axis A is listed twice"),
        (lambda d: d["axes"].pop("A"), r"axes\.A: missing table"),
        (lambda d: d["axes"].update(B=d["axes"]["A"]), r"axes\.B: unknown axis 'B' \(the axes are X Y Z A C\)"),
        (lambda d: d["rotary"][1].update(direction=[2.0, 0.0, 0.0]), "rotary axes A and C are parallel"),
        (lambda d: d["rotary"][0].update(carrier="head"), "list the table axes first"),
        (lambda d: d["rotary"][0].update(carrier="spindle"), r"rotary\[1\]\.carrier: must be .table. or .head."),
        (lambda d: d["rotary"][0].update(axis="U"), r"rotary\[1\]\.axis: must be A, B or C"),
        (lambda d: d["rotary"][0].update(direction=[1.0, 0.0]), r"rotary\[1\]\.direction: must be 3 numbers"),
        (lambda d: d["rotary"][0].update(dirction=[1.0, 0.0, 0.0]), r"rotary\[1\]\.dirction: unknown field; did you mean 'direction'"),
        (lambda d: d["tool"].update(direction=[1.0, 0.0, 0.0]), "the tool direction is along rotary axis A"),
        (lambda d: d.update(offsets={"dx": 1.0}), "a generic machine has no \\[offsets\\]"),
        (lambda d: d.update(kinematics="xyzbc-trt"), r"work: \[work\] belongs to kinematics = .generic."),
    ],
)  # fmt: skip
def test_generic_file_errors(change, match):
    d = _ac_file()
    change(d)
    with pytest.raises(MachineFileError, match=match):
        Machine.from_dict(d, source="m.toml")


def test_a_program_with_the_machines_rotary_addresses():
    """An A/C program reads on the A/C machine; its B word, or an A word on a B/C machine,
    is an error naming the machine's axes."""
    text = ("TRAORI\nG0 X0 Y0 Z50 A0 C0\nG0 X1 Y2 Z3 A30 C45\nM64\nG4 F0.2\nM65\n"
            "G0 X4 Y5 Z6 A-20 C10\nM64\nG4 F0.2\nM65\nTRAFOOF\nM30\n")  # fmt: skip
    prog = nc.parse(text, "p.mpf", rotary=AC.rotary_names)
    assert prog.n_holes == 2
    np.testing.assert_allclose(hole_poses(prog, AC)[0], [1, 2, 3, 30, 45])
    with pytest.raises(NCError, match=r"p.mpf:2: axis word 'A0': axis A is not a machine axis "
                                      r"\(the machine's axes are X Y Z B C"):  # fmt: skip
        nc.parse(text, "p.mpf")
    with pytest.raises(
        NCError, match=r"axis B is not a machine axis \(the machine's axes are X Y Z A C"
    ):
        nc.parse(text.replace("A30", "B30"), "p.mpf", rotary=AC.rotary_names)
    # a program read for other axes is refused, not misread
    from holeseq.errors import ReachError

    b = nc.parse(text.replace("A", "B"), "p.mpf")
    with pytest.raises(ReachError, match="read for rotary axes B C, machine 'ac-trunnion' has A C"):
        hole_poses(b, AC)


def test_vector_program_on_a_head_head_machine():
    """A3 B3 C3 tool vectors become the head's axes, nearest the previous hole's, and the
    beam points along each vector."""
    vecs = [(0.0, 0.0, 1.0), (0.5, 0.0, 1.0), (0.0, 0.5, 1.0), (-0.3, -0.3, 1.0)]
    lines = ["TRAORI", "G0 X0 Y0 Z50 B0 C0"]
    for k, v in enumerate(vecs):
        lines += [f"G0 X{k} Y0 Z0 A3={v[0]} B3={v[1]} C3={v[2]}", "M64", "G4 F0.1", "M65"]
    prog = nc.parse("\n".join([*lines, "TRAFOOF", "M30"]) + "\n", "v.mpf", rotary=HH.rotary_names)
    p = hole_poses(prog, HH)
    for row, v in zip(p, vecs, strict=True):
        np.testing.assert_allclose(
            HH.tool_direction(row), np.array(v) / np.linalg.norm(v), atol=1e-12
        )
    assert np.all(np.abs(p[:, 3]) <= 180.0) and not HH.reach_problems(HH.to_machine(p))
    assert math.isclose(p[0, 3], 0.0) and math.isclose(p[0, 4], 0.0)


def test_random_chains_round_trip_and_solve():
    """On random chains of every kind: to_workpiece(to_machine(p)) = p, and every rotary
    solution of a pose's beam gives that beam."""
    rng = np.random.default_rng(5)
    for m in random_chain_machines(40, seed=4):
        for _ in range(10):
            p = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-170, 170, 2)]
            np.testing.assert_allclose(m.to_workpiece(m.to_machine(p)), p, atol=1e-8)
            v = m.tool_direction(p)
            sols = m.rotary_for_direction(v, near=tuple(p[3:]))
            assert sols
            for a, b in sols:
                np.testing.assert_allclose(m.tool_direction([0, 0, 0, a, b]), v, atol=1e-7)
