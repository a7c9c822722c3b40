"""The program as the control runs it: real CAM shapes in, holes re-ordered only within a
stretch of one modal state, and a verify that proves the same job by the model."""

import itertools
import json
import random
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from holeseq import Machine, MachineFileError, NCError, VerificationError, nc
from holeseq.cli import main
from holeseq.machine import approach_pose, hole_poses, programmed_coordinates
from holeseq.nc.sinumerik import format_program, parse
from holeseq.pipeline import estimate, optimize

from ..helpers import DATA, shuffled_within_groups

PROGRAMS = DATA / "programs"
EXPECTED = json.loads((PROGRAMS / "expected.json").read_text())
HEAD = "G90\nTRAORI\nORIWKS\n"


# -- the corpus ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_cam_programs_read_reorder_and_verify(name, tmp_path):
    exp = EXPECTED[name]
    p = nc.read(PROGRAMS / name)
    assert p.n_holes == exp["holes"]
    assert [len(g) for g in p.groups] == exp["groups"]
    assert p.firing_time_s == pytest.approx(exp["firing_time_s"])
    assert p.firing_unknown == exp["firing_unknown"]
    assert p.transformation == exp["transformation"]
    sections = [list(x) for x in p.sections]
    assert sections == exp.get("sections", [sections[0]] * len(p.groups))
    out = tmp_path / name
    for seed in range(3):
        order = shuffled_within_groups(p, seed)
        rep = nc.write(p, order, out)
        assert (rep.holes, rep.groups) == (p.n_holes, len(p.groups))
        q = nc.read(out)
        if p.orientation_mode == "ORIVECT" or any(h.orientation == "vector" for h in p.holes):
            # tool vectors: the rotary solution is the control's, nearest the hole before;
            # the tool tip and the beam are the program's
            m = Machine.default()
            a, b = hole_poses(q, m), hole_poses(p, m)[order]
            np.testing.assert_allclose(a[:, :3], b[:, :3], atol=1e-12)
            np.testing.assert_allclose(m.tool_direction(a), m.tool_direction(b), atol=1e-12)
        else:
            np.testing.assert_array_equal(hole_poses(q), hole_poses(p)[order])
        # header and footer intact, every comment kept (; and, in ISO, ( ))
        a, b = (PROGRAMS / name).read_text(), out.read_text()
        comments = r";.*" if p.dialect == "sinumerik" else r";.*|\([^)]*\)"
        assert sorted(re.findall(comments, a)) == sorted(re.findall(comments, b))
    # and optimized: never slower, the bound below, the written program the same job
    res = optimize(p, Machine.default(), time_limit=0.3, quiet=True)
    s = res.summary()
    assert s["optimized_travel_s"] <= s["original_travel_s"]
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    assert (s["optimized_cycle_s"] is None) == (exp["firing_unknown"] > 0)
    nc.verify(p, nc.parse(nc.format(p, res.order), "o" + (PROGRAMS / name).suffix))


def test_several_traori_sections_are_several_stretches():
    p = nc.read(PROGRAMS / "nx_two_tools.mpf")
    ((_, sep),) = [item for item in p.layout if item[0] == "separator"]
    texts = [p.blocks[i].text for i in sep.blocks]
    assert texts == ["N200 G0 Z60", "N210 M9", "N220 TRAFOOF", 'N230 T="LASER2" M6',
                     "N240 TRAORI", "N250 M8"]  # fmt: skip
    assert sep.reason == "line 25: M9 switches the assist gas — holes are not moved across it"


def test_sections_of_different_modes_are_each_timed_by_their_own():
    """5-axis holes under TRAORI ORIAXES (s3 with axis-interpolated angles), then 3-axis
    holes without a transformation (machine axes, s1): every move timed as the section it
    goes into runs, the approach included."""
    from holeseq.motion.trajectory import travel_time

    p = nc.read(PROGRAMS / "two_operations_5ax_3ax.mpf")
    m = Machine.default()
    poses = hole_poses(p, m)
    # the 3-axis holes' coordinates are machine axes: B = C = 0 leaves them as written
    np.testing.assert_allclose(poses[4:, :3], programmed_coordinates(p, m)[4:, :3])
    np.testing.assert_allclose(m.to_machine(poses[4:]), programmed_coordinates(p, m)[4:], atol=1e-9)
    approach, _ = approach_pose(p, m)
    walk = [approach, *poses]
    moves = list(itertools.pairwise(walk))  # the first four into TRAORI holes
    want = [travel_time(m, a, b, "s3", "tcp-axes-linear") for a, b in moves[:4]]
    want += [travel_time(m, a, b, "s1", "joint") for a, b in moves[4:]]
    est = estimate(p, m)
    assert est["travel_s"] == pytest.approx(sum(want), rel=1e-9)
    assert est["strategy"] == "s3+s1" and est["path"] == "tcp-axes-linear+joint"
    assert [(r["groups"], r["strategy"], r["controller"]) for r in est["sections"]] == [
        ([1, 1], "s3", "sinumerik-traori"), ([2, 2], "s1", "sinumerik-rtliof")]  # fmt: skip
    # a strategy given applies to every section, each on its own path; a controller too
    given = estimate(p, m, strategy="s2")["sections"]
    assert [(r["strategy"], r["path"]) for r in given] == [("s2", "tcp-axes-linear"),
                                                          ("s2", "joint")]  # fmt: skip
    (one,) = estimate(p, m, controller="linuxcnc")["sections"]
    assert one["groups"] == [1, 2] and one["strategy"] == "linuxcnc"


def test_sections_of_different_modes_optimize_and_verify(tmp_path):
    out, js = tmp_path / "o.mpf", tmp_path / "s.json"
    src = PROGRAMS / "two_operations_5ax_3ax.mpf"
    assert main(["optimize", str(src), "-o", str(out), "--json", str(js), "--time-limit", "1"]) == 0
    s = json.loads(js.read_text())
    assert s["verified"] and [r["strategy"] for r in s["sections"]] == ["s3", "s1"]
    assert s["optimized_travel_s"] <= s["original_travel_s"]
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    q = nc.read(out)
    assert q.sections == nc.read(src).sections
    # a 3-axis hole moved into the TRAORI section: another job
    text = src.read_text()
    bad = text.replace("N90 G0 X40 Y-20 Z0 B20 C30", "N90 G0 X50 Y40 Z2")
    bad = bad.replace("N280 G0 X50 Y40 Z2", "N280 G0 X40 Y-20 Z0 B20 C30")
    with pytest.raises(VerificationError, match="not the same job: group 1"):
        nc.verify(nc.read(src), parse(bad, "bad.mpf"))


def test_mcall_positions_are_holes_and_stay_in_their_region():
    p = nc.read(PROGRAMS / "mcall_3axis.mpf")
    assert [g.tolist() for g in p.groups] == [[0, 1, 2, 3], [4, 5, 6]]
    assert all(h.body == [] for h in p.holes)
    # holes of the first MCALL region moved into the second: not the same job
    text = (PROGRAMS / "mcall_3axis.mpf").read_text()
    b = parse(text.replace("X20 Y10\n", "X60 Y11\n").replace("X60 Y10\n", "X20 Y10\n"), "b.mpf")
    with pytest.raises(VerificationError, match="not the same job"):
        nc.verify(p, b)


def test_holes_without_rotary_words_keep_the_rotary_axes_and_are_written_so():
    p = nc.read(PROGRAMS / "mcall_3axis.mpf")
    np.testing.assert_array_equal(programmed_coordinates(p)[:, 3:], 0.0)
    text = format_program(p, [3, 2, 1, 0, 4, 5, 6])
    moves = [ln for ln in text.splitlines() if ln.startswith("G0 X")]
    # Z, B and C: no hole of its region writes them, so none is added (Z stays where the
    # cycle leaves it, at its retract plane)
    assert moves[1] == "G0 X10 Y30" and not any(re.search(r" [ZBC]", ln) for ln in moves[1:])


# -- the wrong jobs that used to be marked verified -----------------------------------------
@pytest.mark.parametrize(
    ("between", "first_group"),
    [
        ("G0 Z60\nCYCLE800(1,\"TC1\",0,57,0,0,0,30,0)\n", 2),  # a swivel after a retract
        ("M8\n", 2), ("M9\n", 2), ("M3\n", 2), ("M5\n", 2), ("T2\nM6\n", 2),
        ("G60\n", 2), ("BRISK\n", 2), ("G70\n", 2), ("AROT RPL=30\n", 2), ("D2\n", 2),
        ("M0\n", 2), ("M1\n", 2), ("L100\n", 2),
    ],
)  # fmt: skip
def test_state_changes_between_holes_are_never_moved(between, first_group):
    body = ("G0 X0 Y0 Z0 B0 C0\nM64\nG0 X1 Y0 Z0 B0 C0\nM64\n" + between
            + "G0 X2 Y0 Z0 B0 C0\nM64\nG0 X3 Y0 Z0 B0 C0\nM64\n")  # fmt: skip
    p = parse(HEAD + body + "G0 Z50\nM30\n", "t.mpf")
    assert [len(g) for g in p.groups] == [first_group, 4 - first_group]
    # moving a hole across the state change: its state differs, verify refuses
    swapped = body.replace("G0 X1 Y0", "G0 X9 Y0").replace("G0 X2 Y0", "G0 X1 Y0")
    swapped = swapped.replace("G0 X9 Y0", "G0 X2 Y0")
    q = parse(HEAD + swapped + "G0 Z50\nM30\n", "q.mpf")
    with pytest.raises(VerificationError, match="not the same job: group 1"):
        nc.verify(p, q)


def test_approach_with_gas_on_and_final_retract_with_gas_off_are_not_holes():
    text = HEAD + ("G0 X0 Y0 Z50 B0 C0\nM8\nG0 X1 Y0 Z0 B0 C0\nM64\nG0 X2 Y0 Z0 B0 C0\nM64\n"
                   "G0 Z50\nM9\nM30\n")  # fmt: skip
    p = parse(text, "t.mpf")
    assert p.n_holes == 2 and p.lines == [6, 8]
    assert [b.text for b in p.header][-2:] == ["G0 X0 Y0 Z50 B0 C0", "M8"]
    assert [b.text for b in p.footer] == ["G0 Z50", "M9", "M30"]


@pytest.mark.parametrize("ch", ["\x0c", "\x0b", "\x85", "\u2028", "\u2029", "\x1c"])
def test_control_characters_inside_a_comment_do_not_end_the_block(ch):
    text = HEAD + f"G0 X0 Y0 Z0 B0 C0 ; a{ch}M0 X99 Y99 Z99\nM64\nG0 X1 Y0 Z0 B0 C0\nM64\nM30\n"
    p = parse(text, "t.mpf")
    assert p.n_holes == 2 and len(p.blocks) == 8
    out = format_program(p, [1, 0])
    assert f"; a{ch}M0 X99 Y99 Z99\n" in out and out.count("\n") == 8
    assert parse(out, "o.mpf").n_holes == 2


@pytest.mark.parametrize(
    ("word", "msg"),
    [("XNAN", "X value 'NAN' is not a number"), ("BINF", "B value 'INF' is not a number"),
     ("CInfinity", "C value 'Infinity' is not a number"), ("X=NAN", "X value 'NAN' is not finite"),
     ("Y=-INF", "Y value '-INF' is not finite")],
)  # fmt: skip
def test_not_a_number_where_a_number_belongs(word, msg):
    with pytest.raises(NCError, match=re.escape(f"t.mpf:4: {msg}")):
        parse(HEAD + f"G0 Z0 {word}\nM64\nM30\n", "t.mpf")


def test_a_state_change_the_hole_undoes_itself_moves_with_it():
    text = HEAD + ("G0 X0 Y0 Z50 B0 C0\nM9\n"
                   "G0 X1 Y0 Z0 B0 C0\nM8\nM64\nG4 F0.2\nM65\nM9\n"
                   "G0 X2 Y0 Z0 B0 C0\nM8\nM64\nG4 F0.3\nM65\nM9\n"
                   "G0 X3 Y0 Z0 B0 C0\nM8\nM64\nM65\n"  # gas left on: not undone
                   "G0 X4 Y0 Z0 B0 C0\nM64\nG0 Z50\nM9\nM30\n")  # fmt: skip
    p = parse(text, "u.mpf")
    assert p.lines == [6, 12, 22] and [len(g) for g in p.groups] == [2, 1]
    assert [p.blocks[i].text for i in p.holes[0].body] == ["M8", "M64", "G4 F0.2", "M65", "M9"]
    ((_, sep),) = [it for it in p.layout if it[0] == "separator"]
    assert sep.reason.startswith("line 19: M8 switches the assist gas")
    out = format_program(p, [1, 0, 2])
    assert "G0 X2 Y0 Z0 B0 C0\nM8\nM64\nG4 F0.3\nM65\nM9\nG0 X1" in out
    nc.verify(p, parse(out, "o.mpf"))
    # the state before the first hole is not known (no M9 before it): its M8 .. M9 is no undo
    q = parse(text.replace("B0 C0\nM9\n", "B0 C0\n", 1), "q.mpf")
    assert q.lines[0] == 11


# -- real programs that used to be refused -------------------------------------------------
def test_punch_tape_header_and_declarations():
    text = ("%_N_PART_MPF\n;$PATH=/_N_MPF_DIR\nN5 DEF REAL A, B\nN6 DEF INT K=3\n"
            "N10 TRAORI\nN20 G0 X0 Y0 Z0 B0 C0\nN30 M64\nN40 G0 X1 Y0 Z0 B0 C0\nN50 M64\nN60 M30\n")  # fmt: skip
    p = parse(text, "t.mpf")
    assert p.n_holes == 2 and p.header_end == 5
    assert format_program(p, [0, 1]) == text


def test_block_skipped_firing_block_round_trips_in_a_numbered_program():
    text = "N10 TRAORI\nN20 G0 X0 Y0 Z0 B0 C0\n/N30 M64\nN40 G0 X1 Y0 Z0 B0 C0\nN50 M64\nN60 M30\n"
    p = parse(text, "t.mpf")
    out = format_program(p, [1, 0])
    assert out.splitlines()[4] == "/N50 M64"
    nc.verify(p, parse(out, "o.mpf"))


@pytest.mark.parametrize(
    ("dwell", "seconds", "unknown"),
    [("G4 F0.5", 0.5, 0), ("G4 F=R1", 0.25, 0), ("G4 F=R7", 0.0, 1), ("G4 S3", 0.18, 0),
     ("G4 P500", 0.0, 1)],
)  # fmt: skip
def test_dwell_times(dwell, seconds, unknown):
    p = parse(HEAD + f"R1=0.25\nS1000 M3\nG0 X0 Y0 Z0 B0 C0\n{dwell}\nM30\n", "t.mpf")
    assert p.firing_time_s == pytest.approx(seconds) and p.firing_unknown == unknown
    assert any("not counted" in w for w in p.warnings) == bool(unknown)


def test_unknown_firing_time_is_unknown_in_the_summary(tmp_path):
    from holeseq.pipeline import estimate, optimize

    p = nc.read(PROGRAMS / "dwell_unknown.mpf")
    s = optimize(p, Machine.default(), time_limit=0.5, quiet=True).summary()
    assert s["firing_unknown_holes"] == 1 and s["original_cycle_s"] is None
    assert s["optimized_cycle_s"] is None and s["firing_time_s"] == pytest.approx(0.4)
    assert estimate(p, Machine.default())["cycle_s"] is None


def test_writer_keeps_each_positioning_block_s_own_words_in_their_order():
    p = parse(HEAD + "G0 C5 B10 Z0 Y2 X1\nM64\nG0 Y3\nM64\nM30\n", "t.mpf")
    lines = format_program(p, [1, 0]).splitlines()
    assert lines[3:7] == ["G0 Y3 X1 Z0 B10 C5", "M64", "G0 C5 B10 Z0 Y2 X1", "M64"]


# -- what fires is configurable -------------------------------------------------------------
def test_firing_words_from_the_machine_file_and_the_command_line(tmp_path, capsys):
    f = tmp_path / "p.mpf"
    f.write_text(HEAD + "G0 X0 Y0 Z0 B0 C0\nPERCUSS(3)\nG0 X1 Y0 Z0 B0 C0\nPERCUSS(3)\nM30\n")
    m = tmp_path / "m.toml"
    m.write_text(Machine.default().to_toml() + '\n[nc]\nfiring = ["PERCUSS", "G4"]\n')
    assert Machine.from_toml(m).firing == ("PERCUSS", "G4")
    assert main(["inspect", str(f), "--json"]) == 2  # no firing word by default: no holes
    assert "no holes found" in capsys.readouterr().err
    assert main(["inspect", str(f), "--json", "--machine", str(m)]) == 0
    assert json.loads(capsys.readouterr().out)["holes"] == 2
    assert main(["inspect", str(f), "--json", "--firing", "PERCUSS"]) == 0
    assert json.loads(capsys.readouterr().out)["holes"] == 2
    out = tmp_path / "o.mpf"
    assert main(["optimize", str(f), "--machine", str(m), "-o", str(out), "--quiet",
                 "--time-limit", "0.2"]) == 0  # fmt: skip
    m.write_text(Machine.default().to_toml() + '\n[nc]\nfiring = ["M64", "1X"]\n')
    with pytest.raises(MachineFileError, match=r"nc.firing: firing word '1X' is not G4"):
        Machine.from_toml(m)


# -- a property: every hole fires in the state it had ------------------------------------------
# A small simulation of the control written for this test (not the reader's): each state word
# sets its group; a frame word replaces (TRANS/ROT) or adds (A-forms); an axis is where the
# last block that wrote it put it, until a block that re-maps or may move the axes (offset,
# units, frame, transformation, subprogram call, swivel) leaves it somewhere not known, the
# same for every hole that runs before the axis is written again.
SIM_GROUPS = {"M8": "gas", "M9": "gas", "G60": "path", "G64": "path", "SOFT": "acc",
              "BRISK": "acc", "D1": "offset", "D2": "offset", "G70": "units", "G71": "units",
              "TRAORI": "trafo", "TRAFOOF": "trafo"}  # fmt: skip
SIM_MOVES = {"D1", "D2", "G70", "G71", "TRAORI", "TRAFOOF", "TRANS", "ROT", "ATRANS", "AROT",
             "L100", "CYCLE800"}  # fmt: skip


def simulate(text: str) -> dict:
    """Hole (its X) -> the state when it fires: modal groups, frames, axis positions."""
    state, frame, seen, x, pos, events = {}, [], {}, None, {}, 0
    for line in text.split("\n"):
        code = line.split(";")[0].strip()
        if not code:
            continue
        if code.startswith("G0 "):
            for w in code.split()[1:]:
                pos[w[0]] = float(w[1:])
            x = pos["X"] if " X" in code else None
            continue
        if code in ("M64", "M65") or code.startswith("G4"):
            if x is not None:
                seen.setdefault(x, (tuple(sorted(state.items())), tuple(frame),
                                    tuple(sorted(pos.items()))))  # fmt: skip
            continue
        word = code.split()[0].split("(")[0]
        if word in ("M8", "M9") and x is not None:  # a hole's own gas on/off: still its blocks
            state["gas"] = word
            continue
        if word in ("TRANS", "ROT"):
            frame = [code]
        elif word in ("ATRANS", "AROT", "CYCLE800"):
            frame = [*frame, code]
        elif word in SIM_GROUPS:
            state[SIM_GROUPS[word]] = word
        if word in SIM_MOVES:
            events += 1
            pos = {a: ("unknown", events) for a in pos}
        x = None
    return seen


STATE_CHANGES = ["M8", "M9", "G60", "G64", "SOFT", "BRISK", "D1", "D2", "G70", "G71",
                 "TRANS X5", "ROT Z10", "AROT Z5", "ATRANS Y2", "TRAFOOF\nTRAORI", "L100",
                 'CYCLE800(1,"TC1",0,57,0,0,0,0,0,15)']  # fmt: skip


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.just("hole"), st.just("hole"), st.sampled_from(STATE_CHANGES)),
                min_size=2, max_size=30), st.integers(0, 10_000))  # fmt: skip
def test_every_hole_fires_in_the_state_it_had(items, seed):
    """Holes write X (their identity) and any of Y Z B C; re-ordered within their groups, each
    fires in the same modal state, frame and axis positions as in the input."""
    rng = random.Random(seed)
    lines, k = ["G0 X0 Y0 Z50 B0 C0", "M8"], 0
    for it in items:
        if it == "hole":
            k += 1
            fire = rng.choice(["M64\nG4 F0.1\nM65", "M64", "G4 F0.2", "M64\nSTOPRE\nM65",
                               "M8\nM64\nG4 F0.1\nM65\nM9", "M9\nM64\nM8"])  # fmt: skip
            axes = [f"{a}{rng.randint(-9, 40)}" for a in "YZBC" if rng.random() < 0.6]
            lines.append(" ".join(["G0", f"X{k}", *axes]) + f"\n{fire}")
        else:
            lines.append(it)
    if k == 0:
        return
    text = HEAD + "\n".join(lines) + "\nG0 Z50\nM30\n"
    p = parse(text, "p.mpf")
    assert p.n_holes == k
    out = format_program(p, shuffled_within_groups(p, seed))
    nc.verify(p, parse(out, "o.mpf"))
    assert simulate(out) == simulate(text)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from([*list("XYZBCGMNFTDRH0123456789.-= ;\n/"), "\x0c", "\x85",
                                 "\u2028", "M8\n", "M64\n", "G0 ", "TRAORI\n", "CYCLE800()",
                                 "MCALL ", "CYCLE82(1)", "G4 F=R1", "NAN", "%"]),
                max_size=60).map("".join))  # fmt: skip
def test_fuzzed_programs_raise_only_nc_errors_and_verify(text):
    try:
        p = parse(text, "fuzz.mpf")
    except NCError:
        return
    q = parse(format_program(p, shuffled_within_groups(p, 0)), "fuzz2.mpf")
    nc.verify(p, q)
