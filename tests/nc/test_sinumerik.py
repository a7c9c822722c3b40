import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from holeseq import InputError, Machine, NCError, VerificationError, nc
from holeseq.machine import hole_axes, hole_poses
from holeseq.nc.sinumerik import DEFAULT_FIRING, format_program, parse

from ..helpers import BRACKET_FIRING

HEAD = "G90\nTRAORI\nORIWKS\n"


def prog(body: str, head: str = HEAD, tail: str = "G0 Z50\nM30\n"):
    return parse(head + body + tail, "t.mpf")


# -- reading ----------------------------------------------------------------------------
def test_bracket_structure(data_dir):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    assert p.n_holes == 5
    assert [g.tolist() for g in p.groups] == [[0, 1, 2], [3, 4]]
    assert [k for k, _ in p.layout] == ["group", "separator", "group"]
    assert p.transformation == "TRAORI"
    assert p.orientation_mode == "ORIWKS" and p.orientation_mode_written
    assert p.numbered and p.number_start == 10 and p.number_step == 10
    assert p.lines == [8, 12, 14, 18, 22]
    assert p.firing_time_s == pytest.approx(0.25 + 0.5 + 0.25)
    # header is everything before the first hole, footer from the last retract on
    assert [b.line for b in p.header][-1] == 7
    assert p.footer[0].text.startswith("N220 G0 Z80")


def test_modal_axes_resolved(data_dir):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    poses = hole_poses(p)
    np.testing.assert_array_equal(poses[0], [10, 5, 0, 30, 0])
    np.testing.assert_array_equal(poses[1], [20, 5, 0, 30, 0])  # X only, rest modal
    np.testing.assert_array_equal(poses[2], [20, 15, 0, 45, 90])
    np.testing.assert_array_equal(poses[3], [-10, -5, 1.5, -20, 180])
    assert p.holes[1].words["C"] == "C=DC(0.0)"  # the word as written, carried modally


def test_forms_of_axis_words():
    p = prog("G0 X=1.5 Y-2 Z=AC(3) B=10 C=DC(20)\nM64\nG0X1Y2Z3B4C5\nM64\n")
    np.testing.assert_array_equal(hole_poses(p)[0], [1.5, -2, 3, 10, 20])
    np.testing.assert_array_equal(hole_poses(p)[1], [1, 2, 3, 4, 5])


def test_exponent_numbers():
    p = prog("G0 X1.5EX2 Y0 Z0 B0 C0\nM64\n")
    assert hole_poses(p)[0, 0] == 150.0


def test_acp_warns():
    p = prog("G0 X0 Y0 Z0 B0 C=ACP(90)\nM64\n")
    assert any("ACP(90)" in w for w in p.warnings)


def test_firing_words_make_holes():
    # the defaults
    for firing in ("M64", "M65", "G4 F1", "G04 F1", "H2", "M64 H1", "CYCLE82(10, 0, 1, -2, , 0.5)"):
        p = prog(f"G0 X0 Y0 Z0 B0 C0\n{firing}\n")
        assert p.n_holes == 1, firing
    # subprograms and cycles of one's own only when named as firing
    words = (*DEFAULT_FIRING, "L100", "FIRE", "PULSE")
    for firing in ("L100", "L100 P3", "FIRE(3)", 'CALL "PULSE"'):
        p = parse(HEAD + f"G0 X0 Y0 Z0 B0 C0\n{firing}\nG0 Z50\nM30\n", "t.mpf", words)
        assert p.n_holes == 1, firing
        with pytest.raises(NCError, match="no holes found"):
            parse(HEAD + f"G0 X0 Y0 Z0 B0 C0\n{firing}\nG0 Z50\nM30\n", "t.mpf")


def test_what_is_not_firing_is_never_a_hole():
    """A positioning block followed by a state change (gas on, a tool change, a swivel, a
    subprogram not named as firing) is not a hole, and the state change splits the holes."""
    for block in ("M8", "M9", "M3", "M5", "T2 M6", "D2", "CYCLE800(1,\"TC1\",0,57,0,0,0,30,0)",
                  "G60", "BRISK", "G70", "AROT RPL=30", "M0", "M1", "L100", "MSG(\"X\")"):  # fmt: skip
        body = (f"G0 X0 Y0 Z0 B0 C0\nM64\nG0 X1 Y0 Z0 B0 C0\nM64\nG0 Z60\n{block}\n"
                "G0 X2 Y0 Z0 B0 C0\nM64\nG0 X3 Y0 Z0 B0 C0\nM64\n")  # fmt: skip
        p = prog(body)
        assert p.n_holes == 4, block
        assert [g.tolist() for g in p.groups] == [[0, 1], [2, 3]], block
        sep = [item for k, item in p.layout if k == "separator"]
        assert len(sep) == 1 and "holes are not moved across it" in sep[0].reason, block


def test_settings_do_not_make_holes():
    # a positioning followed only by comments / settings is not a hole
    p = prog("G0 X9 Y9 Z9 B0 C0\n; note\nSOFT\nG0 X0 Y0 Z0 B0 C0\nM64\n")
    assert p.n_holes == 1
    assert p.header_end == 6


def test_g1_motion_is_a_separator():
    p = prog("G0 X0 Y0 Z0 B0 C0\nM64\nG1 X5 F100\nG0 X1 Y0 Z0 B0 C0\nM64\n")
    assert [k for k, _ in p.layout] == ["group", "separator", "group"]


def test_vectors(data_dir):
    p = nc.read(data_dir / "vector.mpf")
    assert p.orientation_mode == "ORIVECT"
    assert p.n_holes == 3
    assert all(h.orientation == "vector" for h in p.holes)
    poses = hole_poses(p, Machine.default())
    np.testing.assert_allclose(poses[0, 3:], [0, 0])
    np.testing.assert_allclose(poses[1, 3:], [45, 0])
    assert abs(poses[2, 3]) == pytest.approx(90)


def test_vector_missing_components_are_zero():
    p = prog("G0 X0 Y0 Z0 A3=1 C3=1\nM64\n")
    assert p.holes[0].values["B3"] == 0.0
    assert p.holes[0].words["B3"] == "B3=0"


def test_no_traori_means_machine_axes():
    p = parse("G90\nG0 X10 Y0 Z0 B90 C0\nM64\nM30\n", "m.mpf")
    assert p.transformation == "none"
    m = Machine.default()
    np.testing.assert_allclose(hole_axes(p, m)[0], [10, 0, 0, 90, 0])
    np.testing.assert_allclose(m.to_machine(hole_poses(p, m))[0], [10, 0, 0, 90, 0], atol=1e-12)


def test_traori_n_and_orimks():
    p = prog("G0 X0 Y0 Z0 B0 C0\nM64\n", head="TRAORI(2)\nORIMKS\n")
    assert p.transformation == "TRAORI" and p.orientation_mode == "ORIMKS"


def test_an_orientation_mode_change_between_holes_is_a_new_section():
    p = prog("G0 X0 Y0 Z0 B0 C0\nM64\nORIMKS\nG0 X1 Y0 Z0 B0 C0\nM64\nTRAFOOF\n"
             "G0 X2 Y0 Z0 B0 C0\nM64\n")  # fmt: skip
    assert [len(g) for g in p.groups] == [1, 1, 1]
    assert p.sections == [("TRAORI", "ORIWKS"), ("TRAORI", "ORIMKS"), ("none", "ORIMKS")]
    assert [h.transformation for h in p.holes] == ["TRAORI", "TRAORI", "none"]


def test_default_orientation_mode():
    p = prog("G0 X0 Y0 Z0 B0 C0\nM64\n", head="TRAORI\n")
    assert p.orientation_mode == "ORIWKS" and not p.orientation_mode_written


def test_comments_and_strings():
    p = prog('MSG("a;b")\nG0 X0 Y0 Z0 B0 C0 ; X99 is not a word\nM64 ; fire\n')
    assert hole_poses(p)[0, 0] == 0.0
    assert p.n_holes == 1


def test_lower_case_and_block_skip():
    p = prog("/g0 x1 y2 z3 b4 c5\nm64\n")
    np.testing.assert_array_equal(hole_poses(p)[0], [1, 2, 3, 4, 5])


def test_duplicate_warning():
    p = prog("G0 X0 Y0 Z0 B0 C0\nM64\nG0 X0 Y0 Z0 B0 C0\nM64\n")
    assert any("duplicate" in w for w in p.warnings)


def test_latin1_file(tmp_path):
    f = tmp_path / "p.mpf"
    f.write_bytes("; Bohrung für Düse\nTRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\nM30\n".encode("latin-1"))
    p = nc.read(f)
    assert p.encoding == "latin-1"
    out = tmp_path / "o.mpf"
    nc.write(p, [0], out)
    assert out.read_bytes().startswith("; Bohrung für".encode("latin-1"))


# -- refusals ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("GOTOF END\n", r"t.mpf:4: control flow \(GOTOF\)"),
        ("IF R1==1 GOTOB A\n", r"t.mpf:4: control flow \(IF\)"),
        ("WHILE R1<3\n", r"t.mpf:4: control flow \(WHILE\)"),
        ("MARK1:\n", r"t.mpf:4: label 'MARK1'"),
        ("G0 X=R1+5 Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: hole coordinate 'X=R1\+5'.*R-parameter expression"),
        ("G0 X1.2.3 Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: malformed number '1.2.3' for address X"),
        ("G0 X--5 Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: malformed number '--5' for address X"),
        ("G0 X=1.2.3 Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: malformed number '1.2.3' for X"),
        ("G0 X0 Y0 Z0 B0 C0\nQ5\n", r"t.mpf:5: unknown address word 'Q5'"),
        ("G0 X0 Y0 Z0 B0 C0 E3\n", r"t.mpf:4: unknown address word 'E3'"),
        ("G0 X0 Y0 Z0 A10 C0\n", r"t.mpf:4: axis word 'A10': axis A is not a machine axis"),
        ("G0 X=NAN Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: X value 'NAN' is not finite"),
        ("G0 X1EX999 Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: X value '1EX999' is not finite"),
        ("G0 X Y0 Z0 B0 C0\n", r"t.mpf:4: address X has no value"),
        ("G0 X0 Y0 Z0 B0 C0\nM64\nG91\nG0 X1 Y0 Z0 B0 C0\nM64\n", r"t.mpf:7: hole coordinate 'X1': incremental coordinate is not supported"),
        ("G0 X0 Y0 Z0 B0 C0\nM64\nM30\nG0 X1 Y0 Z0 B0 C0\nM64\n", r"t.mpf:6: program end inside the hole region"),
        ("G0 X0 Y0 Z0 B0 C0\nM64\nG0 X=IC(2)\nM64\n", r"t.mpf:6: hole coordinate 'X=IC\(2\)'.*incremental"),
        ("G0 X0 Y0 Z0 B0 C0 A3=1\nM64\n", r"t.mpf:4: tool orientation given both as B/C and as A3/B3/C3"),
        ("G0 XNAN Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: X value 'NAN' is not a number"),
        ("G0 X0 Y0 Z0 BINF C0\nM64\n", r"t.mpf:4: B value 'INF' is not a number"),
        ("G0 X=-INF Y0 Z0 B0 C0\nM64\n", r"t.mpf:4: X value '-INF' is not finite"),
        ("G0 X0 Y0 Z0\nM64\nSCALE X2\nG0 X1 Y0 Z0\nM64\n", r"t.mpf:7: hole without rotary words under a frame holeseq does not compute \(SCALE X2\)"),
        ("G0 X0 Y0 Z0\nM64\nCYCLE800(1,\"TC1\",0,64,0,0,0,30,20,0)\nG0 X1 Y0 Z0\nM64\n", r"t.mpf:7: hole without rotary words under a frame holeseq does not compute \(CYCLE800"),
        ("G0 X0 Y0 Z0\nM64\nTRAFOOF\nCYCLE800(1,\"TC1\",0,57,0,0,0,30,0,0)\nG0 X1 Y0 Z0 B30 C0\nM64\n", r"t.mpf:8: rotary words under a swivelled plane \(CYCLE800\) without TRAORI"),
        ("G0 X0 Y0 B0 C0\nM64\n", r"t.mpf:4: hole: axis Z was never programmed"),
        ("G0 X0 Y0 Z0 B0 C0 X1\nM64\n", r"t.mpf:4: axis X written twice"),
        ('MSG("open\n', r"t.mpf:4: unbalanced parenthesis"),
        ('CALL "PULSE\n', r"t.mpf:4: unterminated string"),
        ("G0 X0 Y0 Z0 B0 C0\nFOO(1\n", r"t.mpf:5: unbalanced parenthesis"),
    ],
)  # fmt: skip
def test_refusals(body, match):
    with pytest.raises(NCError, match=match):
        prog(body)


def test_expression_inherited_by_hole():
    with pytest.raises(NCError, match=r"t.mpf:5: hole coordinate 'Z=R2'.*set at line 4"):
        prog("G0 Z=R2\nG0 X0 Y0 B0 C0\nM64\n")


def test_no_holes():
    with pytest.raises(NCError, match=r"t.mpf: no holes found"):
        prog("G0 X0 Y0 Z0 B0 C0\nG0 X1\n")


def test_missing_file(tmp_path):
    with pytest.raises(NCError, match=r"nope.mpf: file not found"):
        nc.read(tmp_path / "nope.mpf")


def test_binary_file(tmp_path):
    f = tmp_path / "bin.mpf"
    f.write_bytes(b"G0 X0\x00\x01")
    with pytest.raises(NCError, match="not a text file"):
        nc.read(f)


# -- writing and verifying ----------------------------------------------------------------
def _reverse_groups(p):
    return np.concatenate([g[::-1] for g in p.groups]).tolist()


def test_identity_write_of_explicit_program_is_byte_identical(examples_dir):
    text = (examples_dir / "panel.mpf").read_text()
    p = parse(text, "panel.mpf")
    assert format_program(p, range(p.n_holes)) == text


def test_parse_write_parse_identity(data_dir):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    text = format_program(p, range(p.n_holes))
    q = parse(text, "again.mpf", BRACKET_FIRING)
    assert [h.key() for h in q.holes] == [h.key() for h in p.holes]
    assert [[q.blocks[j].body for j in h.body] for h in q.holes] == [
        [p.blocks[j].body for j in h.body] for h in p.holes
    ]
    # and once written explicitly, a second round trip is the identity on the text
    assert format_program(q, range(q.n_holes)) == text
    nc.verify(p, q)


def test_reorder_writes_every_axis_and_renumbers(tmp_path, data_dir):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    out = tmp_path / "o.mpf"
    rep = nc.write(p, _reverse_groups(p), out)
    assert (rep.holes, rep.groups, rep.blocks) == (5, 2, len(p.blocks))
    assert "firing blocks" in rep.checks and "hole poses" in rep.checks
    lines = out.read_text().splitlines()
    assert lines[7] == "N60 G0 Y15.0 B=45.0 C90 X20.0 Z0.0"  # its own words first, in order
    assert lines[8] == "N70 FIRE_HOLE(12)"
    assert lines[10] == "N90 G0 X20.0 Y5.0 Z0.0 B30.0 C=DC(0.0) ; modal: Y Z B C as before"
    assert lines[11] == "N100 L100 P2"
    assert lines[12] == "N110 G0 X10.0 Y5.0 Z0.0 B30.0 C=DC(0.0) ; first hole"
    numbers = [int(x.split()[0][1:]) for x in lines if x.startswith("N")]
    assert numbers == list(range(10, 10 * len(numbers) + 1, 10))
    q = nc.read(out, firing=BRACKET_FIRING)
    np.testing.assert_array_equal(hole_poses(q), hole_poses(p)[[2, 1, 0, 4, 3]])


def test_order_must_keep_groups(data_dir, tmp_path):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    with pytest.raises(NCError, match="mixes holes of group 1"):
        nc.write(p, [3, 1, 0, 2, 4], tmp_path / "o.mpf")
    with pytest.raises(NCError, match="not a permutation"):
        nc.write(p, [0, 0, 2, 3, 4], tmp_path / "o.mpf")
    assert not (tmp_path / "o.mpf").exists()


def test_never_overwrites_input(tmp_path, data_dir):
    f = tmp_path / "b.mpf"
    f.write_text((data_dir / "bracket.mpf").read_text())
    p = nc.read(f, firing=BRACKET_FIRING)
    with pytest.raises(InputError, match="refusing to overwrite the input"):
        nc.write(p, range(5), f)
    nc.write(p, [1, 0, 2, 3, 4], f, overwrite_input=True)
    assert hole_poses(nc.read(f, firing=BRACKET_FIRING))[0, 0] == 20.0


def test_failed_verification_leaves_no_file(tmp_path, data_dir, monkeypatch):
    p = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    from holeseq.nc import sinumerik

    real = sinumerik.format_program
    broken = nc.Dialect("sinumerik", (".mpf",), sinumerik.parse, sinumerik.read,
                        lambda prog, order: real(prog, order).replace("G4 F.5", "G4 F5"))  # fmt: skip
    monkeypatch.setitem(nc.DIALECTS, "sinumerik", broken)
    out = tmp_path / "o.mpf"
    with pytest.raises(VerificationError, match="group 1: the hole at line"):
        nc.write(p, range(5), out)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("old", "new", "match"),
    [
        ("N80 G4 F0.25", "N80 G4 F0.3", "group 1: the hole"),
        ("N200 G0 X-20.0", "N200 G0 X-20.5", "group 2: the hole"),
        ("N20 T1 D1", "N20 T2 D1", "header differs"),
        ("N230 TRAFOOF", "N230 TRAFOOF\nN235 M5", "footer differs"),
        ("N150 G0 Z60", "N150 G0 Z70", "separator at line 17 differs"),
        (
            "N190 M65\n",
            "N190 M65\nN195 G0 X5 Y5 Z5 B0 C0\nN196 M64\n",
            "6 holes, the original has 5",
        ),
    ],
)
def test_verify_catches_changes(data_dir, old, new, match):
    text = (data_dir / "bracket.mpf").read_text()
    assert old in text
    a = parse(text, "a.mpf", BRACKET_FIRING)
    b = parse(text.replace(old, new), "b.mpf", BRACKET_FIRING)
    with pytest.raises(VerificationError, match=match):
        nc.verify(a, b)


def test_verify_accepts_reordering_and_renumbering(data_dir):
    a = nc.read(data_dir / "bracket.mpf", firing=BRACKET_FIRING)
    b = parse(format_program(a, _reverse_groups(a)), "b.mpf", BRACKET_FIRING)
    rep = nc.verify(a, b)
    assert (rep.holes, rep.groups) == (a.n_holes, len(a.groups)) == (5, 2)


def test_verify_moving_hole_across_groups_fails(data_dir):
    text = (data_dir / "bracket.mpf").read_text()
    a = parse(text, "a.mpf", BRACKET_FIRING)
    # swap a hole of group 1 with one of group 2 by editing coordinates
    b = parse(text.replace("N100 G0 X20.0 ;", "N100 G0 X-20.0 Y-5.0 Z1.5 B-20.0 C180.0 ;")
              .replace("N200 G0 X-20.0 Y-5.0 Z1.5 B-20.0 C180.0", "N200 G0 X20.0 Y5.0 Z0.0 B30.0 C=DC(0.0)")
              .replace("N110 L100 P2", "N110 CALL \"PULSE\"").replace("N210 CALL \"PULSE\"", "N210 L100 P2"),
              "b.mpf", BRACKET_FIRING)  # fmt: skip
    with pytest.raises(VerificationError, match="group 1"):
        nc.verify(a, b)


def test_crlf_preserved(tmp_path):
    text = "TRAORI\r\nG0 X0 Y0 Z0 B0 C0\r\nM64\r\nG0 X1 Y0 Z0 B0 C0\r\nM64\r\nM30\r\n"
    p = parse(text, "p.mpf")
    out = format_program(p, [1, 0])
    assert out.count("\r\n") == 6 and "\n\n" not in out


# -- fuzzing ----------------------------------------------------------------------------
NC_ALPHABET = st.sampled_from(
    [*list('XYZBCGMNFLRQAE0123456789.-+=;() \n"/:_'), "TRAORI", "G0 ", "M64\n", "A3=", "DC(", "IF ", "G4 F"]
)  # fmt: skip


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(NC_ALPHABET, max_size=80).map("".join))
def test_fuzz_reader_raises_only_nc_errors(text):
    try:
        p = parse(text, "fuzz.mpf")
    except NCError:
        return
    # whatever it accepts, it can write back and verify
    q = parse(format_program(p, range(p.n_holes)), "fuzz2.mpf")
    nc.verify(p, q)


@settings(max_examples=60, deadline=None)
@given(st.randoms(use_true_random=False), st.integers(2, 12))
def test_random_reorders_verify(rnd, n):
    body = "".join(
        f"G0 X{rnd.uniform(-50, 50):.3f} Y{rnd.uniform(-50, 50):.3f}"
        + (f" Z{rnd.uniform(-5, 5):.2f}" if rnd.random() < 0.5 else "")
        + f" B{rnd.uniform(-60, 60):.1f} C{rnd.uniform(-180, 180):.1f}\nM64\nG4 F{rnd.random():.2f}\n"
        for _ in range(n)
    )
    p = prog(body, head=HEAD + "G0 Z0\n")
    order = list(range(p.n_holes))
    rnd.shuffle(order)
    q = parse(format_program(p, order), "q.mpf")
    assert nc.verify(p, q).holes == p.n_holes
    np.testing.assert_array_equal(hole_poses(q), hole_poses(p)[order])
