import numpy as np
import pytest

from holeseq import NCError, VerificationError, nc
from holeseq.machine import hole_poses
from holeseq.nc.holelist import format_csv, parse_csv

TEXT = "id,x,y,z,b,c,group\nA,0,0,0,0,0,0\nB,1.50,2,0,10,20,0\nC,5,5,1,0,0,1\nD,6,5,1,0,0,1\n"


def test_read(tmp_path):
    f = tmp_path / "h.csv"
    f.write_text(TEXT)
    h = nc.read(f)
    assert h.n_holes == 4
    assert [g.tolist() for g in h.groups] == [[0, 1], [2, 3]]
    np.testing.assert_array_equal(hole_poses(h)[1], [1.5, 2, 0, 10, 20])


def test_without_group_column_and_any_column_order():
    h = parse_csv("x,y,z,b,c,id\n0,0,0,0,0,a\n1,1,1,1,1,b\n")
    assert h.ids == ["a", "b"] and len(h.groups) == 1


def test_write_keeps_fields_verbatim(tmp_path):
    h = parse_csv(TEXT, "h.csv")
    out = tmp_path / "o.csv"
    nc.write(h, [1, 0, 3, 2], out)
    lines = out.read_text().splitlines()
    assert lines[1] == "B,1.50,2,0,10,20,0"
    rep = nc.verify(h, nc.read(out))
    assert (rep.holes, rep.groups) == (h.n_holes, len(h.groups))


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("id,x,y,z,b\n1,0,0,0,0\n", r"h.csv:1: header must name.*missing c"),
        ("id,x,y,z,b,c\n1,0,0,zero,0,0\n", r"h.csv:2: z: z = 'zero' is not a number"),
        ("id,x,y,z,b,c\n1,0,0,0,0,inf\n", r"h.csv:2: c: c = 'inf' is not finite"),
        ("id,x,y,z,b,c\n1,0,0,0,0,nan\n", r"h.csv:2: c: c = 'nan' is not finite"),
        ("id,x,y,z,b,c\n1,0,0,0,0\n", r"h.csv:2: 5 fields, the header has 6"),
        ("id,x,y,z,b,c\n1,0,0,0,0,0\n1,1,0,0,0,0\n", r"h.csv:3: id: id '1' repeats line 2"),
        ("id,x,y,z,b,c,group\n1,0,0,0,0,0,a\n", r"h.csv:2: group: group = 'a' is not an integer"),
        ("id,x,y,z,b,c,group\n1,0,0,0,0,0,0\n2,0,0,0,0,0,1\n3,0,0,0,0,0,0\n", r"h.csv:4: group: group 0 is not contiguous"),
        ("id,x,y,z,b,c\n", r"h.csv: no holes"),
        ("", r"h.csv: empty hole list"),
    ],
)  # fmt: skip
def test_errors(text, match):
    with pytest.raises(NCError, match=match):
        parse_csv(text, "h.csv")


def test_verify_detects_changed_row():
    a = parse_csv(TEXT, "a.csv")
    b = parse_csv(TEXT.replace("B,1.50", "B,1.51"), "b.csv")
    with pytest.raises(VerificationError, match="group 1 holds other holes"):
        nc.verify(a, b)


def test_order_keeps_groups():
    h = parse_csv(TEXT, "h.csv")
    with pytest.raises(NCError, match="mixes holes of group 1"):
        format_csv(h, [2, 0, 1, 3])
