"""Frames as numbers (TRANS/ROT/ATRANS/AROT, CYCLE800 axis by axis), and the holes placed by
them: 3+2 drilling under a swivel, and axes left where a block before the holes put them."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from holeseq import InputError, Machine, NCError, VerificationError, nc
from holeseq.machine import approach_pose, hole_axes, hole_poses
from holeseq.motion.trajectory import travel_time
from holeseq.nc.frames import IDENTITY, frame_step
from holeseq.nc.sinumerik import format_program, parse


def step(frame, text, plane=17.0):
    """The frame after one frame block, read by the program reader's lexer."""
    p = parse("TRAORI\n" + text + "\nG0 X0 Y0 Z0 B0 C0\nM64\nM30\n", "f.mpf")
    blk = p.blocks[1]
    toks = [t for t in blk.tokens if not (t.kind == "address" and t.name == "N")]
    return frame_step(frame, toks[0].name, toks[0], toks[1:], plane)


def test_trans_rot_and_their_additive_forms():
    f = step(IDENTITY, "TRANS X10 Y20")
    np.testing.assert_allclose(f.apply([1, 0, 0]), [11, 20, 0])
    f = step(f, "AROT Z90")  # about the shifted origin
    np.testing.assert_allclose(f.apply([1, 0, 0]), [10, 21, 0], atol=1e-12)
    f = step(f, "ATRANS X5")  # along the turned X
    np.testing.assert_allclose(f.apply([0, 0, 0]), [10, 25, 0], atol=1e-12)
    # TRANS replaces the whole programmable frame; alone, it resets it
    np.testing.assert_allclose(step(f, "TRANS X1").apply([0, 0, 0]), [1, 0, 0], atol=1e-12)
    assert step(f, "TRANS").apply([1, 2, 3]).tolist() == [1, 2, 3]


@pytest.mark.parametrize("angles", [(30, 0, 0), (0, 20, 0), (0, 0, 45), (10, -25, 70)])
def test_rot_with_several_angles_turns_in_rpy_order(angles):
    x, y, z = angles
    f = step(IDENTITY, f"ROT X{x} Y{y} Z{z}")
    want = Rotation.from_euler("ZYX", [z, y, x], degrees=True).as_matrix()  # Z, Y', X''
    np.testing.assert_allclose(f.total.R, want, atol=1e-12)


@pytest.mark.parametrize(("plane", "axis"), [(17.0, "z"), (18.0, "y"), (19.0, "x")])
def test_rpl_turns_in_the_working_plane(plane, axis):
    f = step(IDENTITY, "ROT RPL=30", plane)
    want = Rotation.from_euler(axis, 30, degrees=True).as_matrix()
    np.testing.assert_allclose(f.total.R, want, atol=1e-12)


@pytest.mark.parametrize(("mode", "seq"), [(57, "XYZ"), (27, "ZYX"), (45, "XZY")])
def test_cycle800_axis_by_axis(mode, seq):
    f = step(IDENTITY, f'CYCLE800(1,"TC1",0,{mode},5,0,0,30,-20,15,0,0,2)')
    R = Rotation.from_euler(seq, [30, -20, 15], degrees=True).as_matrix()  # intrinsic
    np.testing.assert_allclose(f.total.R, R, atol=1e-12)
    # TRANS _X0.. : rotations : ATRANS _X1..
    np.testing.assert_allclose(f.apply([0, 0, 0]), np.array([5, 0, 0]) + R @ [0, 0, 2])
    np.testing.assert_allclose(f.tool_direction(), R[:, 2], atol=1e-12)
    # a programmable frame inside the swivel; CYCLE800() deselects the swivel only
    g = step(f, "TRANS X1")
    np.testing.assert_allclose(g.apply([0, 0, 0]), f.apply([1, 0, 0]), atol=1e-12)
    h = step(g, "CYCLE800()")
    assert h.swivel is None and h.apply([0, 0, 0]).tolist() == [1, 0, 0]


@pytest.mark.parametrize(
    "text",
    ["SCALE X2", "MIRROR X0", "PAROT", 'CYCLE800(1,"TC1",0,64,0,0,0,30,20,0)', "ROT Z=R1"],
)
def test_frames_not_computed_are_unknown(text):
    f = step(IDENTITY, text)
    assert f.unknown == text.upper()


SWIVEL = 'CYCLE800(1,"TC1",0,57,0,0,0,30,0,0)'  # 30 deg about X, axis by axis


def three_plus_two(swivel=SWIVEL, trafo="TRAFOOF"):
    return (
        f"G90 G71 G17\nT1 D1\n{trafo}\nG0 X0 Y0 Z50 B0 C0\n{swivel}\n"
        "G0 X10 Y0 Z2\nM64\nG0 X40 Y30 Z2\nM64\nG0 X-20 Y35 Z2\nM64\nG0 Z50\nCYCLE800()\nM30\n"
    )


def test_holes_under_a_swivel_point_the_tool_along_its_z():
    p = parse(three_plus_two(), "s.mpf")
    assert [len(g) for g in p.groups] == [3]
    assert all(h.swivel_rotary and h.implicit == ("B", "C") for h in p.holes)
    m = Machine.default()
    poses = hole_poses(p, m)
    R = Rotation.from_euler("X", 30, degrees=True).as_matrix()
    xyz = np.array([[10, 0, 2], [40, 30, 2], [-20, 35, 2]], float)
    np.testing.assert_allclose(poses[:, :3], xyz @ R.T, atol=1e-12)
    # the tool direction of every hole: the swivel's Z
    for b, c in poses[:, 3:]:
        d = [np.sin(np.radians(b)) * np.cos(np.radians(c)),
             np.sin(np.radians(b)) * np.sin(np.radians(c)), np.cos(np.radians(b))]  # fmt: skip
        np.testing.assert_allclose(np.abs(np.dot(d, R[:, 2])), 1.0, atol=1e-12)
    # the rotary axes stand still between the holes; the machine's linear axes move by the
    # programmed moves turned into machine coordinates
    q = m.to_machine(poses)
    np.testing.assert_allclose(q[1:, 3:], q[:1, 3:].repeat(2, 0), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(q[1, :3] - q[0, :3]),
                               np.linalg.norm(xyz[1] - xyz[0]), rtol=1e-12)  # fmt: skip


def test_swivelled_holes_are_written_without_the_rotary_words_the_swivel_replaced():
    """The approach's B0 C0 come before the swivel: written into the re-ordered holes, they
    would turn the rotary axes back (a wrong job that used to be verified)."""
    p = parse(three_plus_two(), "s.mpf")
    out = format_program(p, [2, 0, 1])
    holes = [ln for ln in out.splitlines() if ln.startswith("G0 X") and "Z2" in ln]
    assert holes == ["G0 X-20 Y35 Z2", "G0 X10 Y0 Z2", "G0 X40 Y30 Z2"]
    nc.verify(p, parse(out, "o.mpf"))


def test_swivelled_holes_are_timed_in_the_swivelled_plane():
    text = three_plus_two()
    p = parse(text, "s.mpf")
    m = Machine.default()
    from holeseq.pipeline import estimate

    est = estimate(p, m, start="free")
    poses = hole_poses(p, m)
    want = sum(travel_time(m, poses[k], poses[k + 1], "s1", "joint") for k in range(2))
    assert est["travel_s"] == pytest.approx(want, rel=1e-12)
    # the same holes without the swivel: another time (the plane is turned)
    flat = estimate(parse(three_plus_two(swivel="M8"), "f.mpf"), m, start="free")
    assert flat["travel_s"] != pytest.approx(want, rel=1e-6)


def test_rot_under_no_transformation_turns_the_machine_axes():
    p = parse("G0 X0 Y0 Z50\nROT Z90\nG0 X100 Y0 Z0\nM64\nG0 X0 Y0 Z0\nM64\nM30\n", "r.mpf")
    np.testing.assert_allclose(hole_axes(p)[0], [0, 100, 0, 0, 0], atol=1e-12)


def test_a_hole_writing_an_axis_the_holes_before_it_kept_starts_a_new_group():
    """After a subprogram call the axes are wherever it left them: holes that do not write Z
    run there, so a hole writing Z may not be moved before them."""
    text = ("TRAORI\nG0 X0 Y0 Z5 B0 C0\nL100\nG0 X1 Y0 B0 C0\nM64\nG0 X2 Y0 B0 C0\nM64\n"
            "G0 X3 Y0 Z7 B0 C0\nM64\nG0 X4 Y0 B0 C0\nM64\nM30\n")  # fmt: skip
    p = parse(text, "k.mpf")
    assert [len(g) for g in p.groups] == [2, 2]
    ((_, sep),) = [it for it in p.layout if it[0] == "separator"]
    assert sep.blocks == [] and "line 8: writes Z" in sep.reason and "L100 at line 3" in sep.reason
    assert p.holes[0].implicit == ("Z",) and p.holes[2].implicit == ()
    out = format_program(p, [1, 0, 3, 2])
    assert "G0 X2 Y0 B0 C0\n" in out and "G0 X4 Y0 B0 C0 Z7\n" in out
    q = parse(out, "o.mpf")
    assert [len(g) for g in q.groups] == [2, 2]
    nc.verify(p, q)
    # the hole that writes Z moved before the holes that keep it: another job
    bad = text.replace("G0 X1 Y0 B0 C0", "G0 X9 Y0 Z7 B0 C0").replace(
        "G0 X3 Y0 Z7 B0 C0", "G0 X1 Y0 B0 C0")  # fmt: skip
    with pytest.raises(VerificationError, match="not the same job"):
        nc.verify(p, parse(bad, "b.mpf"))


def test_the_approach_is_unknown_after_a_block_that_moves_the_axes():
    p = parse(three_plus_two(trafo="TRAORI"), "s.mpf")
    assert approach_pose(p) is None
    q = parse("TRAORI\nG0 X0 Y0 Z50 B0 C0\nM8\nG0 X1 Y0 Z0 B0 C0\nM64\nM30\n", "a.mpf")
    assert approach_pose(q) is not None


def test_unknown_frame_with_rotary_words_is_timed_without_it_and_says_so():
    p = parse("TRAORI\nSCALE X2\nG0 X1 Y0 Z0 B10 C0\nM64\nG0 X2 Y0 Z0 B10 C0\nM64\nM30\n",
              "u.mpf")  # fmt: skip
    assert any("frame holeseq does not compute (SCALE X2)" in w for w in p.warnings)
    with pytest.raises(NCError, match=r"u.mpf:3: hole without rotary words"):
        parse("TRAORI\nSCALE X2\nG0 X1 Y0 Z0\nM64\nM30\n", "u.mpf")


def test_an_axis_left_where_an_earlier_group_put_it_is_written_or_pins_that_group():
    """Group 2's holes do not write Z. Without a state change between, Z is where group 1's
    last hole left it: written out with the value the program gave it. After D2 (another
    length offset) it may not be written: group 1's last hole stays last."""
    g1 = "G0 X1 Y0 Z5 B0 C0\nM64\nG0 X2 Y0 Z9 B0 C0\nM64\nG0 X3 Y0 Z7 B0 C0\nM64\n"
    g2 = "G0 X4 Y0 B0 C0\nM64\nG0 X5 Y1 B0 C0\nM64\n"
    p = parse("TRAORI\n" + g1 + "M8\n" + g2 + "M30\n", "w.mpf")
    assert p.pinned_last == frozenset() and p.holes[3].implicit == ()
    out = format_program(p, [1, 2, 0, 3, 4])
    assert "G0 X4 Y0 B0 C0 Z7\n" in out
    nc.verify(p, parse(out, "o.mpf"))

    text = "TRAORI\n" + g1 + "D2\n" + g2 + "M30\n"
    q = parse(text, "w.mpf")
    assert q.pinned_last == frozenset({0}) and q.holes[3].implicit == ("Z",)
    with pytest.raises(NCError, match=r"w\.mpf: order moves the hole at line 6 from the end"):
        format_program(q, [2, 0, 1, 3, 4])
    bad = text.replace("X3 Y0 Z7", "X9 Y0 Z7").replace("X1 Y0 Z5", "X3 Y0 Z7")
    bad = bad.replace("X9 Y0 Z7", "X1 Y0 Z5")
    with pytest.raises(VerificationError, match="not the same job: group 2"):
        nc.verify(q, parse(bad, "b.mpf"))
    from holeseq.pipeline.optimizer import optimize

    with pytest.raises(
        InputError, match=r"--start hole:3 is the last hole of group 1, which stays"
    ):
        optimize(q, Machine.default(), time_limit=0.2, start="hole:3", quiet=True)
    for seed in range(3):
        res = optimize(q, Machine.default(), time_limit=0.2, seed=seed, quiet=True)
        assert res.order[2] == 2  # X3, the last hole of group 1, stays last
        nc.verify(q, parse(format_program(q, res.order), "o.mpf"))


def test_inspect_says_which_frame_each_group_is_drilled_in(capsys):
    import json

    from holeseq.cli import main

    from ..helpers import DATA

    assert main(["inspect", str(DATA / "programs" / "swivel_3plus2.mpf"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert [(f["group"], f["words"]) for f in d["frames"]] == [
        (1, ['CYCLE800(1,"TC1",0,27,0,0,0,0,20,0,0,0,0,1)']),
        (2, ['CYCLE800(1,"TC1",0,27,0,0,0,90,35,0,0,0,0,1)']),
    ]
    np.testing.assert_allclose([f["tool_deg"] for f in d["frames"]], [[20, 0], [35, 90]], atol=1e-9)
    assert d["pinned_groups"] == [] and not any(f["unknown"] for f in d["frames"])
