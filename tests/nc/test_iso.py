"""ISO programs (Fanuc-style, LinuxCNC RS274NGC) on the job model: what is read, what is
refused, and that the rewrite is the same job."""

from __future__ import annotations

import random

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from holeseq import NCError, VerificationError, nc
from holeseq.machine import hole_poses
from holeseq.nc import iso

from ..helpers import DATA, shuffled_within_groups

PROGRAMS = DATA / "programs"
HEAD = "%\n(test)\nG21 G90 G17\nG43.4 H1\nG0 X0 Y0 Z50 B0 C0\n"
TAIL = "G0 Z50\nG49\nM2\n%\n"


def hole(x, y, b=10.0, c=20.0, fire="M64 P0\nG4 P0.2\nM65 P0\n"):
    return f"G0 X{x} Y{y} Z0 B{b} C{c}\n{fire}"


def program(*holes, head=HEAD, tail=TAIL):
    return head + "".join(holes) + tail


def test_comments_framing_numbers_and_block_skip():
    text = ("%\nO0042 (PART 42)\nN10 G21 G90 (mm, absolute) G17\n/N20 M1\nG43.4 H1\n"
            "N30 G0 X1 (first) Y2 Z0 B10 C20 ; hole one\nN40 M64 P0\nN50 G4 P0.5\nN60 M65 P0\n"
            "N70 G0 X3 Y4 Z0 B12 C25\nN80 M64 P0\nN90 G4 X0.25\nN100 M65 P0\nM30\n%\n")  # fmt: skip
    p = iso.parse(text, "p.ngc")
    assert p.dialect == "iso" and p.n_holes == 2 and p.numbered
    assert p.firing_time_s == pytest.approx(0.75)  # G4 P and G4 X in seconds
    np.testing.assert_allclose(hole_poses(p)[:, :2], [[1, 2], [3, 4]])
    out = nc.format(p, [1, 0])
    assert "(first)" in out and "; hole one" in out and out.startswith("%\nO0042 (PART 42)\n")
    nc.verify(p, iso.parse(out, "p.ngc"))


def test_parameters_are_constants_or_refused():
    text = program(hole(1, 2, fire="M64 P0\nG4 P#1\nM65 P0\n"), hole("#2", 5),
                   head=HEAD + "#1 = 0.4\n#2=7.5\n")  # fmt: skip
    p = iso.parse(text, "p.ngc")
    assert p.firing_time_s == pytest.approx(0.4 + 0.2)
    assert hole_poses(p)[1, 0] == 7.5
    with pytest.raises(
        NCError,
        match=r"p.ngc:\d+: hole coordinate 'X#3': expression or computed # parameter is not",
    ):
        iso.parse(program(hole(1, 2), hole("#3", 5), head=HEAD + "#3 = [#2 * 2]\n"), "p.ngc")
    with pytest.raises(NCError, match=r"hole coordinate 'X\[1\+2\]'"):
        iso.parse(program(hole("[1+2]", 2), hole(1, 5)), "p.ngc")


@pytest.mark.parametrize(
    ("insert", "match"),
    [
        ("o100 while [#1 LT 3]\n", r"o-word 'O100 WHILE \[#1 LT 3\]' \(while\): subprograms, loops"),
        ("o<pulse> call\n", r"subprogram call 'O<PULSE> CALL': list its name in \[nc\] firing"),
        ("O2000\n", r"program number after the first block"),
        ("G0 X1 (open\n", "unterminated comment"),
        ("G0 X1 Y2 I0.2 K0.9\n", r"tool vector 'I0.2 K0.9': write I, J and K together"),
        ("G0 X1 Y2 Z0 A5 C0\nM64 P0\n", r"axis A is not a machine axis \(the machine's axes are X Y Z B C"),
        ("G0 X1 Y2 Z0 B0 C0 W3\n", r"axis W is not a machine axis"),
        ("G0 G#5 X1\n", r"a computed G word is not supported"),
        ("G0 X1 Y2 Z0 B0 C0 $3\n", r"unexpected character '\$'"),
    ],
)  # fmt: skip
def test_refusals_name_line_and_reason(insert, match):
    text = program(hole(1, 2), insert + hole(3, 4))
    with pytest.raises(NCError, match=match):
        iso.parse(text, "p.ngc")


def test_firing_subprogram_call_when_listed():
    text = program(hole(1, 2, fire="o<pulse> call\n"), hole(3, 4, fire="o<pulse> call\n"))
    p = iso.parse(text, "p.ngc", firing=["PULSE"])
    assert p.n_holes == 2 and p.firing_unknown == 2


def test_m66_wait_with_its_words_fires_when_listed():
    fire = "M64 P0\nM66 P0 L3 Q5\nM65 P0\n"
    text = program(hole(1, 2, fire=fire), hole(3, 4, fire=fire))
    p = iso.parse(text, "p.ngc", firing=["M64", "M65", "M66"])
    assert p.n_holes == 2 and len(p.groups) == 1
    # not listed: the wait is a state change, holes are not moved across it
    q = iso.parse(text, "p.ngc")
    assert [len(g) for g in q.groups] == [1, 1]
    assert "M66" in next(item for kind, item in q.layout if kind == "separator").reason


def test_incremental_and_inch_holes_are_refused():
    with pytest.raises(NCError, match=r"incremental coordinate is not supported"):
        iso.parse(program(hole(1, 2), "G91\n" + hole(3, 4)), "p.ngc")
    with pytest.raises(NCError, match=r"hole under G20 \(inch\)"):
        iso.parse(program(hole(1, 2), head=HEAD.replace("G21", "G20")), "p.ngc")


def test_blocks_that_move_by_themselves_are_never_holes():
    """G28 Z0 (home through Z0) followed by a firing block is a state change that splits
    the holes, not a hole at Z0."""
    text = program(hole(1, 2), "G28 Z0\nM64 P0\nG4 P0.1\nM65 P0\n", hole(3, 4), hole(5, 6))
    p = iso.parse(text, "p.ngc")
    assert p.n_holes == 3 and [len(g) for g in p.groups] == [1, 2]
    sep = next(item for kind, item in p.layout if kind == "separator")
    assert "G28" in sep.reason


def test_canned_cycle_positions_are_holes_and_stay_in_the_cycle(tmp_path):
    """Every position after G81 is a hole; the rewrite adds no G0 to them (in ISO, G0 would
    end the cycle), and a rewrite that does is refused by verify."""
    p = nc.read(PROGRAMS / "fanuc_g81.nc")
    assert p.n_holes == 5 and all(h.modal_cycle for h in p.holes)
    order = [4, 2, 0, 3, 1]
    out = nc.format(p, order)
    body = [ln for ln in out.splitlines() if ln.startswith(("N70", "N80", "N90", "N100", "N110"))]
    assert len(body) == 5 and not any("G0" in ln for ln in body)
    q = nc.parse(out, "o.nc")
    np.testing.assert_array_equal(hole_poses(q), hole_poses(p)[order])
    nc.verify(p, q)
    bad = out.replace("N80 X", "N80 G0 X", 1)
    with pytest.raises(VerificationError, match="not the same job"):
        nc.verify(p, nc.parse(bad, "o.nc"))


def test_dialect_from_extension_and_content(tmp_path):
    sin = "G90\nTRAORI\nG0 X1 Y2 Z0 B10 C20\nM64\nG4 F0.2\nM65\nTRAFOOF\nM30\n"
    a, b, c = tmp_path / "a.nc", tmp_path / "b.nc", tmp_path / "c.ngc"
    a.write_text(program(hole(1, 2)))
    b.write_text(sin)
    c.write_text(program(hole(1, 2), head=HEAD.replace("G43.4 H1", "G43 H1")))
    assert nc.read(a).dialect == "iso" and nc.read(c).dialect == "linuxcnc"
    assert nc.read(b).dialect == "sinumerik"
    assert nc.read(a, dialect="iso").n_holes == 1


def test_linuxcnc_programs_are_in_world_coordinates_from_the_start(tmp_path):
    """LinuxCNC's 5-axis kinematics run in world coordinates: without any G43.4 a program's
    holes are the tool tip and the rotary joints (timed axis-linear, as its G0 runs); G43.4,
    G43.5 and I J K vectors are refused with the reason."""
    p = nc.read(PROGRAMS / "linuxcnc_tcp.ngc")
    assert p.dialect == "linuxcnc" and p.transformation == "TRAORI"
    assert p.sections == [("TRAORI", "ORIAXES")] * len(p.groups)
    f = tmp_path / "t.ngc"
    f.write_text(program(hole(1, 2)))
    with pytest.raises(NCError, match=r"t.ngc:4: G43.4: LinuxCNC 2.9 has no G43.4/G43.5"):
        nc.read(f)
    f.write_text(program("G0 X1 Y2 Z0 I0 J0 K1\nM64 P0\n", head="G21 G90\n"))
    with pytest.raises(NCError, match=r"LinuxCNC programs give the rotary axes, not a tool vector"):
        nc.read(f)
    with pytest.raises(NCError, match=r"t.ngc:2: tool vector I J K needs G43.5"):
        nc.read(f, dialect="iso")  # as a Fanuc-style program: a vector needs TCP


def test_shuffles_of_a_long_program_verify():
    """A program of 60 holes in three stretches (a gas change, a G54 -> G55 offset change),
    shuffled within them many times: every rewrite re-reads as the same job."""
    rng = random.Random(3)
    parts = [hole(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-30, 30),
                  rng.uniform(-180, 180)) for _ in range(20)]  # fmt: skip
    parts += ["M8\n"] + [hole(k, -k) for k in range(20)]
    parts += ["G55\n"] + [hole(-k, k, 5, 5 * k) for k in range(20)]
    p = iso.parse(program(*parts), "p.ngc")
    assert [len(g) for g in p.groups] == [20, 20, 20]
    for seed in range(30):
        order = shuffled_within_groups(p, seed)
        q = iso.parse(nc.format(p, order), "p.ngc")
        nc.verify(p, q)
        np.testing.assert_array_equal(hole_poses(q), hole_poses(p)[order])


# -- a property and a fuzz, as for the Sinumerik dialect --------------------------------------
# A small simulation of an ISO control written for this test (not the reader's): each state
# word sets its group; an axis is where the last block that wrote it put it, until a block
# that re-maps or may move the axes (tool length, work offset, TCP on/off, G92, G28, a word
# not understood) leaves it somewhere not known.
ISO_GROUPS = {"M8": "gas", "M9": "gas", "G61": "path", "G64": "path", "G43 H2": "offset",
              "G43 H3": "offset", "G54": "wcs", "G55": "wcs", "G49": "trafo",
              "G43.4 H1": "trafo", "G92 X0": "g92", "G28 Z0": "g28", "M66 P0 L3 Q5": "m66"}  # fmt: skip
ISO_MOVES = {"G43 H2", "G43 H3", "G54", "G55", "G49", "G43.4 H1", "G92 X0", "G28 Z0",
             "M66 P0 L3 Q5"}  # fmt: skip
ISO_CHANGES = ["M8", "M9", "G61", "G64", "G43 H2", "G43 H3", "G54", "G55", "G49\nG43.4 H1",
               "G92 X0", "G28 Z0", "M66 P0 L3 Q5", "(a comment line)"]  # fmt: skip


def simulate_iso(text: str) -> dict:
    """Hole (its X) -> the state when it fires: modal groups and axis positions."""
    state, seen, x, pos, events = {}, {}, None, {}, 0
    for line in text.split("\n"):
        code = line.split(";")[0]
        while "(" in code:
            code = code[: code.index("(")] + code[code.index(")") + 1 :]
        code = code.strip()
        if not code or code == "%":
            continue
        if code.startswith("G0 "):
            for w in code.split()[1:]:
                pos[w[0]] = float(w[1:])
            x = pos["X"] if " X" in code else None
            continue
        if code.split()[0] in ("M62", "M63", "M64", "M65") or code.startswith("G4"):
            if x is not None:
                seen.setdefault(x, (tuple(sorted(state.items())), tuple(sorted(pos.items()))))
            continue
        if code in ("M8", "M9") and x is not None:  # a hole's own gas on/off
            state["gas"] = code
            continue
        if code in ISO_GROUPS:
            state[ISO_GROUPS[code]] = code
        if code in ISO_MOVES:
            events += 1
            pos = {a: ("unknown", events) for a in pos}
        x = None
    return seen


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.one_of(st.just("hole"), st.just("hole"), st.sampled_from(ISO_CHANGES)),
                min_size=2, max_size=30), st.integers(0, 10_000))  # fmt: skip
def test_every_iso_hole_fires_in_the_state_it_had(items, seed):
    rng = random.Random(seed)
    lines, k = ["G0 X0 Y0 Z50 B0 C0", "M8"], 0
    for it in items:
        if it == "hole":
            k += 1
            fire = rng.choice(["M64 P0\nG4 P0.1\nM65 P0", "M62 P1", "G4 P0.2",
                               "M8\nM64 P0\nG4 P0.1\nM65 P0\nM9", "M9\nM64 P0\nM8"])  # fmt: skip
            axes = [f"{a}{rng.randint(-9, 40)}" for a in "YZBC" if rng.random() < 0.6]
            lines.append(" ".join(["G0", f"X{k}", *axes]) + f" (hole {k})\n{fire}")
        else:
            lines.append(it)
    if k == 0:
        return
    text = "%\nG21 G90 G17\nG43.4 H1\n" + "\n".join(lines) + "\nG0 Z50\nM2\n%\n"
    p = iso.parse(text, "p.ngc")
    assert p.n_holes == k
    out = nc.format(p, shuffled_within_groups(p, seed))
    nc.verify(p, iso.parse(out, "o.ngc"))
    assert simulate_iso(out) == simulate_iso(text)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from([*list("XYZBCGMNFPHIJKQR0123456789.-#=[] ();\n/%O"),
                                 "M64 P0\n", "G0 ", "G43.4 H1\n", "G81 R1 Z-1\n", "G80\n",
                                 "#1=2\n", "o100 call\n", "G4 P0.1\n", "G28 ", "G91\n"]),
                max_size=60).map("".join))  # fmt: skip
def test_fuzzed_iso_programs_raise_only_nc_errors_and_verify(text):
    try:
        p = iso.parse(text, "fuzz.ngc")
    except NCError:
        return
    q = iso.parse(nc.format(p, shuffled_within_groups(p, 0)), "fuzz2.ngc")
    nc.verify(p, q)


@pytest.mark.parametrize(
    ("old", "new"),
    [("N80 X30. Y10.", "N80 X30. Y10. Z-5."),  # a new depth from here on
     ("N80 X30. Y10.", "N80 Y10.")],  # X from the block before: the cycle's first one
)  # fmt: skip
def test_cycle_positions_must_write_x_and_y_alone(old, new):
    """Re-ordered, a position that changes the cycle's depth, or takes X from the cycle's
    own block, would drill elsewhere: refused, not misread."""
    text = (PROGRAMS / "fanuc_g81.nc").read_text()
    assert old in text
    with pytest.raises(NCError, match="a position in a canned cycle writes"):
        nc.parse(text.replace(old, new), "p.nc")


def test_a_cycle_block_with_other_words_stays_and_splits():
    """A position that also sets R (a new retract plane) is no plain position: it stays where
    it is and the holes are not moved across it."""
    text = (PROGRAMS / "fanuc_g81.nc").read_text().replace("N90 X30. Y20.", "N90 X30. Y20. R3.")
    p = nc.parse(text, "p.nc")
    assert [len(g) for g in p.groups] == [2, 2]
    assert "N90" in nc.format(p, [1, 0, 3, 2]).splitlines()[11]


def test_a_fanuc_millisecond_dwell_is_warned():
    p = iso.parse(program(hole(1, 2, fire="M64 P0\nG4 P500\nM65 P0\n")), "p.nc")
    assert any("G4 P500 read as seconds" in w for w in p.warnings)


def test_dialect_option_on_the_command_line(tmp_path, capsys):
    import json

    from holeseq.cli import main

    f = tmp_path / "part.txt"  # an extension several dialects use
    f.write_text((PROGRAMS / "fanuc_tcp_ijk.nc").read_text().replace("%\n", "", 1))
    assert main(["inspect", str(f), "--dialect", "iso", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["dialect"] == "iso"
    out = tmp_path / "o.txt"
    assert main(["optimize", str(f), "--dialect", "iso", "-o", str(out), "--quiet",
                 "--time-limit", "0.2"]) == 0  # fmt: skip
    assert nc.read(out, dialect="iso").n_holes == 4
    assert main(["inspect", str(f), "--dialect", "linuxcnc"]) == 2
    assert "LinuxCNC 2.9 has no G43.4/G43.5" in capsys.readouterr().err


def test_verify_reads_the_rewrite_in_the_originals_dialect(tmp_path):
    """A LinuxCNC program written under another extension is read back as LinuxCNC (its
    coordinates are world coordinates), and programs of two dialects are never the same job."""
    src = PROGRAMS / "linuxcnc_m64_per_hole.ngc"
    p = nc.read(src)
    out = tmp_path / "o.mpf"
    out.write_text(nc.format(p, [3, 2, 1, 0]))
    assert nc.verify(src, out).holes == 4
    q = iso.parse(out.read_text(), "o.nc")  # as Fanuc-style: no TCP, another job
    with pytest.raises(VerificationError, match="read as iso, the original as linuxcnc"):
        nc.verify(p, q)
