"""Every hole's rotary solution chosen with the order (--configurations choose): the
candidates are the same tool tip and beam direction, the choice along an order is the
brute-force optimum, the written program is the same job geometrically and is timed as
written, and a flipped B without C + 180 deg is caught."""

import itertools
import json
import re

import numpy as np
import pytest

from holeseq import Machine, nc
from holeseq.cli import main
from holeseq.costs.matrix import pair_times
from holeseq.errors import VerificationError
from holeseq.machine import approach_pose, hole_poses
from holeseq.pipeline import estimate, optimize
from holeseq.pipeline.configurations import choose_along, geometric_key, rotary_candidates

from ..helpers import vector_dome

M = Machine.default()


def dome_program(n: int, seed: int) -> str:
    """``n`` holes on a spherical cap, beams along the normals, each hole programmed at a
    random one of its two solutions (as a CAM post working in another order may)."""
    rng = np.random.default_rng(seed)
    lines = ["TRAORI", "ORIWKS", "G0 X0 Y0 Z60 B0 C0"]
    for _ in range(n):
        th, ph = np.radians(rng.uniform(10, 45)), rng.uniform(-np.pi, np.pi)
        d = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        x, y, z = 100.0 * d - [0.0, 0.0, 100.0]
        sols = M.rotary_for_direction(d)
        b, c = sols[int(rng.integers(0, len(sols)))]
        c = (c + 180.0) % 360.0 - 180.0
        lines += [f"G0 X{x:.3f} Y{y:.3f} Z{z:.3f} B{b:.3f} C{c:.3f}", "M64", "G4 F0.1", "M65"]
    return "\n".join([*lines, "G0 Z60", "M30", ""])


def test_candidates_are_the_same_hole():
    job = nc.parse(dome_program(12, 0), "d.mpf")
    P = hole_poses(job, M)
    cand = rotary_candidates(job, M, P)
    assert cand.alternatives == 12 and np.all(cand.count == 2)
    for i in range(12):
        a, b = cand.poses[i, 0], cand.poses[i, 1]
        assert np.array_equal(a, P[i])  # the programmed one first
        assert np.array_equal(a[:3], b[:3])
        assert np.allclose(M.tool_direction(a), M.tool_direction(b), atol=1e-12)
        assert b[3] == pytest.approx(-a[3]) and -180 < b[4] <= 180
    # a tool vector leaves the choice to the control: its hole has no alternative
    vec = nc.parse("TRAORI\nG0 X0 Y0 Z0 A3=0 B3=0.5 C3=0.866\nM64\nM30\n", "v.mpf")
    assert rotary_candidates(vec, M, hole_poses(vec, M)).alternatives == 0


def test_choice_along_an_order_against_brute_force():
    job = nc.parse(dome_program(6, 1), "d.mpf")
    P = hole_poses(job, M)
    cand = rotary_candidates(job, M, P)
    start = approach_pose(job, M)[0]
    order = np.array([3, 0, 5, 1, 4, 2])
    choice, cost = choose_along(M, cand, order, start, "s3", "tcp-great-circle")
    best = np.inf
    for c in itertools.product(range(2), repeat=6):
        poses = cand.choose(np.array(c))
        nodes = np.vstack([poses, start])
        walk = np.r_[6, order]
        best = min(best, pair_times(M, nodes, walk[:-1], walk[1:], "s3", "tcp-great-circle").sum())
    assert cost == pytest.approx(best, rel=1e-12)
    nodes = np.vstack([cand.choose(choice), start])
    walk = np.r_[6, order]
    assert pair_times(M, nodes, walk[:-1], walk[1:], "s3", "tcp-great-circle").sum() == (
        pytest.approx(cost, rel=1e-12)
    )


def test_tiny_part_reaches_the_brute_force_optimum():
    """Five holes: every order and every solution of every hole (120 x 32), from the
    approach; choose writes that optimum, program only the best order of its solutions;
    both bounds below their optimum."""
    job = nc.parse(dome_program(5, 2), "d.mpf")
    P = hole_poses(job, M)
    cand = rotary_candidates(job, M, P)
    start = approach_pose(job, M)[0]
    flat = np.vstack([cand.poses[:, :2].reshape(10, 5), start])
    T = np.zeros((11, 11))
    ii, jj = np.meshgrid(np.arange(11), np.arange(11), indexing="ij")
    T[ii, jj] = pair_times(M, flat, ii.ravel(), jj.ravel(), "s3", "tcp-great-circle").reshape(
        11, 11
    )
    best_any = best_prog = np.inf
    for o in itertools.permutations(range(5)):
        for c in itertools.product(range(2), repeat=5):
            walk = np.r_[10, np.array(o) * 2 + np.array(c)]
            t = T[walk[:-1], walk[1:]].sum()
            best_any = min(best_any, t)
            if not any(c):
                best_prog = min(best_prog, t)
    s = optimize(job, M, time_limit=2.0, quiet=True, configurations="choose").summary()
    assert s["optimized_travel_s"] == pytest.approx(best_any, rel=1e-9)
    assert s["lower_bound_s"] <= best_any * (1 + 1e-9)
    assert s["configurations_changed"] > 0 and s["configuration_alternatives"] == 5
    p = optimize(job, M, time_limit=2.0, quiet=True).summary()
    assert p["optimized_travel_s"] == pytest.approx(best_prog, rel=1e-9)
    assert p["configurations_changed"] == 0 and best_any < best_prog


def test_the_rewrite_is_the_same_job_geometrically_and_a_flipped_b_is_not():
    job = nc.parse(dome_program(40, 3), "d.mpf")
    res = optimize(job, M, time_limit=2.0, quiet=True, configurations="choose")
    s = res.summary()
    assert s["configurations_changed"] > 0
    assert s["optimized_travel_s"] < s["program_configurations_travel_s"]
    with pytest.raises(ValueError, match="need a pose_key"):
        nc.render(job, res.order, rotary=res.rotary)
    # the exact (non-geometric) check refuses other rotary words
    with pytest.raises(VerificationError, match="is not in the original"):
        nc.verify(job, nc.parse(nc.format(job, res.order, res.rotary), "o.mpf"))
    text, rep = nc.render(job, res.order, rotary=res.rotary, pose_key=geometric_key(M))
    assert "hole tool tips and beam directions" in rep.checks
    again = nc.parse(text, "o.mpf")
    # timed as written: the program read back takes what the summary says
    assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    # a hole's B sign flipped without C + 180: another direction, not the same job
    i = next(iter(res.rotary))
    b, c = res.rotary[i]
    line = next(ln for ln in text.splitlines() if re.search(rf"B{b:g}\b", ln) and f"C{c:g}" in ln)
    bad = text.replace(line, line.replace(f"B{b:g}", f"B{-b:g}"), 1)
    with pytest.raises(VerificationError, match="is not in the original"):
        nc.verify(job, nc.parse(bad, "b.mpf"), pose_key=geometric_key(M))


def test_cli_chooses_and_says_so(tmp_path, capsys):
    f = tmp_path / "dome.mpf"
    f.write_text(dome_program(30, 4))
    out, js = tmp_path / "o.mpf", tmp_path / "s.json"
    assert main(["optimize", str(f), "-o", str(out), "--json", str(js), "--time-limit", "2",
                 "--configurations", "choose", "-q"]) == 0  # fmt: skip
    s = json.loads(js.read_text())
    assert s["configurations"] == "choose" and s["verified"] and s["configurations_changed"] > 0
    assert s["optimized_travel_s"] <= s["program_configurations_travel_s"]
    again = nc.read(out)
    assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    capsys.readouterr()
    rep = tmp_path / "r.html"
    assert main(["optimize", str(f), "-o", str(tmp_path / "o2.mpf"), "--time-limit", "1",
                 "--configurations", "choose", "--report", str(rep)]) == 0  # fmt: skip
    assert re.search(r"rotary solutions chosen: \d+ of 30 holes", capsys.readouterr().out)
    html = rep.read_text()
    assert "another rotary solution" in html and "chosen with the order:" in html
    assert main(["optimize", str(f), "-o", str(tmp_path / "p.mpf"), "--configurations", "x"]) == 2


@pytest.mark.parametrize("dialect, ext", [("iso", "tap"), ("linuxcnc", "ngc")])
def test_iso_and_linuxcnc_programs_choose_too(dialect, ext):
    """G43.4 and LinuxCNC's TCP programs: rotary words are axis positions there too; the
    rewrite reads back as the same job, timed as the summary says, above the bound (for
    LinuxCNC's own timing law, which keeps no axis limit, on its own times)."""
    from holeseq.fixtures.sample import PanelSpec, panel_program

    job = nc.parse(panel_program(PanelSpec(holes=40, seed=1), dialect=dialect), f"p.{ext}",
                   dialect=dialect)  # fmt: skip
    res = optimize(job, M, time_limit=1.0, quiet=True, configurations="choose")
    s = res.summary()
    assert s["configuration_alternatives"] == 40
    key = geometric_key(M) if res.rotary else None
    text, _ = nc.render(job, res.order, rotary=res.rotary or None, pose_key=key)
    again = nc.parse(text, f"o.{ext}", dialect=dialect)
    assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)


def test_nothing_to_choose_is_the_programs_result():
    """Tool vectors only (the control chooses): choose changes nothing, keeps the search's
    own bound, and writes the same order as program."""
    text = "TRAORI\n" + "".join(
        f"G0 X{x} Y{y} Z0 A3=0 B3=0.5 C3=0.866\nM64\n" for x, y in [(0, 0), (9, 1), (3, 7), (5, 2)]
    ) + "M30\n"  # fmt: skip
    job = nc.parse(text, "v.mpf")
    c = optimize(job, M, time_limit=0.5, quiet=True, configurations="choose").summary()
    p = optimize(job, M, time_limit=0.5, quiet=True).summary()
    assert c["configuration_alternatives"] == 0 and c["configurations_changed"] == 0
    assert c["optimized_travel_s"] == pytest.approx(p["optimized_travel_s"], rel=1e-12)
    assert c["lower_bound_s"] == pytest.approx(p["lower_bound_s"], rel=1e-12)


@pytest.mark.parametrize("kind", ["ac-trunnion", "head-head", "head-table"])
def test_every_kind_of_machine_chooses(kind):
    """The sample part programmed for an A/C trunnion, a B/C head-head and a C-table/B-head
    machine: their holes have other solutions, choose is never worse than the first order
    with the programmed ones, is proven the same job geometrically, and is timed as written."""
    from holeseq.fixtures.sample import PanelSpec, panel_program

    from ..helpers import EXAMPLES

    m = Machine.from_toml(EXAMPLES / f"machine-{kind}.toml")
    text = panel_program(PanelSpec(holes=60, seed=3), machine=m)
    job = nc.parse(text, "p.mpf", rotary=m.rotary_names)
    res = optimize(job, m, time_limit=1.0, quiet=True, configurations="choose")
    s = res.summary()
    assert s["configuration_alternatives"] > 0
    assert s["optimized_travel_s"] <= s["program_configurations_travel_s"] * (1 + 1e-12)
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    key = geometric_key(m) if res.rotary else None
    out, _ = nc.render(job, res.order, rotary=res.rotary or None, pose_key=key)
    again = nc.parse(out, "o.mpf", rotary=m.rotary_names)
    assert estimate(again, m)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)


def _hole_blocks(text: str) -> list[str]:
    return [ln for ln in text.splitlines() if ln.startswith("G0 X") and "Z60" not in ln]


@pytest.mark.parametrize("configurations", ["program", "choose"])
def test_a_vector_program_is_timed_as_the_control_runs_it(configurations):
    """Without --write-axes the control places every hole nearest the previous one in the
    order written, not where it stood in the program's order: the summary's travel is the
    rewritten program's own, read back, and the bound holds for every choice of solutions
    (the brute-force optimum over every order and solution)."""
    job = nc.parse(vector_dome(5, 6), "v.mpf")
    res = optimize(job, M, time_limit=1.0, quiet=True, configurations=configurations)
    s = res.summary()
    assert s["control_chosen_holes"] == 5 and not res.axes_written and not res.rotary
    text, _ = nc.render(job, res.order)
    assert all("A3=" in ln for ln in _hole_blocks(text))
    again = nc.parse(text, "o.mpf")
    assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    # every order, every solution of every hole, from the approach
    P = hole_poses(job, M)
    cand = rotary_candidates(job, M, P, holes=np.ones(5, dtype=bool))
    assert np.all(cand.count == 2)
    start = approach_pose(job, M)[0]
    flat = np.vstack([cand.poses[:, :2].reshape(10, 5), start])
    ii, jj = np.meshgrid(np.arange(11), np.arange(11), indexing="ij")
    T = pair_times(M, flat, ii.ravel(), jj.ravel(), "s3", "tcp-great-circle").reshape(11, 11)
    best_any = min(
        T[w[:-1], w[1:]].sum()
        for o in itertools.permutations(range(5))
        for c in itertools.product(range(2), repeat=5)
        for w in [np.r_[10, np.array(o) * 2 + np.array(c)]]
    )
    assert s["lower_bound_s"] <= best_any * (1 + 1e-9)


def test_write_axes_writes_the_positions_timed_and_may_choose_them():
    """--write-axes: every vector's block holds the rotary positions the travel was timed
    at (no vector left), proven the same job geometrically, read back as timed; choosing
    them too is never worse, and on this dome better."""
    job = nc.parse(vector_dome(30, 9), "v.mpf")
    got = {}
    for conf in ("program", "choose"):
        res = optimize(job, M, time_limit=1.0, quiet=True, write_axes=True,
                       configurations=conf)  # fmt: skip
        s = got[conf] = res.summary()
        assert s["write_axes"] and s["control_chosen_holes"] == 0 and len(res.axes_written) == 30
        rot = {**res.axes_written, **res.rotary}
        text, rep = nc.render(job, res.order, rotary=rot, pose_key=geometric_key(M))
        assert "hole tool tips and beam directions" in rep.checks
        blocks = _hole_blocks(text)
        assert len(blocks) == 30 and not any("A3=" in ln or "C3=" in ln for ln in blocks)
        assert all(re.search(r" B-?[\d.]+ C-?[\d.]+$", ln) for ln in blocks)
        again = nc.parse(text, "o.mpf")
        assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
        assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    assert got["choose"]["configurations_changed"] > 0
    assert got["choose"]["optimized_travel_s"] < got["program"]["optimized_travel_s"]


def test_write_axes_refuses_iso_vectors(tmp_path):
    from holeseq.errors import InputError

    text = "G43.5 H1\nG0 X0 Y0 Z0 I0 J0.5 K0.866\nM64\nG0 X5 Y0 Z0 I0 J0 K1\nM64\nM30\n"
    job = nc.parse(text, "v.tap", dialect="iso")
    with pytest.raises(InputError, match=r"v\.tap:2: --write-axes: .*G43\.5 I J K"):
        optimize(job, M, time_limit=0.5, quiet=True, write_axes=True)
    f = tmp_path / "v.mpf"
    f.write_text(vector_dome(12, 10))
    out = tmp_path / "o.mpf"
    assert main(["optimize", str(f), "-o", str(out), "--time-limit", "1", "--write-axes",
                 "-q"]) == 0  # fmt: skip
    assert not any("A3=" in ln for ln in _hole_blocks(out.read_text()))


def test_a_hole_list_chooses_and_writes_its_rotary_columns():
    """A CSV hole list is workpiece poses: its holes take other solutions, written in their
    b, c columns (every other field as it was), proven the same tool tips and directions;
    a b sign flipped without c + 180 is not."""
    P = hole_poses(nc.parse(dome_program(30, 11), "d.mpf"), M)
    rows = ["id,x,y,z,b,c,diameter"] + [
        f"h{i},{p[0]:.3f},{p[1]:.3f},{p[2]:.3f},{p[3]:.3f},{p[4]:.3f},0.{i % 7 + 3}"
        for i, p in enumerate(P)
    ]
    job = nc.parse("\n".join(rows) + "\n", "d.csv")
    res = optimize(job, M, time_limit=1.0, quiet=True, configurations="choose")
    s = res.summary()
    assert s["configuration_alternatives"] == 30 and s["configurations_changed"] > 0
    with pytest.raises(VerificationError, match="other holes"):
        nc.render(job, res.order, rotary=res.rotary, pose_key=lambda prog, i: prog.key(i))
    text, rep = nc.render(job, res.order, rotary=res.rotary, pose_key=geometric_key(M))
    assert "hole tool tips and beam directions" in rep.checks
    again = nc.parse(text, "o.csv")
    assert estimate(again, M)["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    i = next(iter(res.rotary))
    out = {r.split(",")[0]: r.split(",") for r in text.splitlines()[1:]}
    src = rows[i + 1].split(",")
    assert out[src[0]][6] == src[6] and out[src[0]][1:4] == src[1:4]
    assert float(out[src[0]][4]) == pytest.approx(res.rotary[i][0], abs=1e-9)
    b = out[src[0]][4]
    bad = text.replace(f"{src[0]},{','.join(out[src[0]][1:4])},{b},",
                       f"{src[0]},{','.join(out[src[0]][1:4])},{-float(b):.10f},")  # fmt: skip
    assert bad != text
    with pytest.raises(VerificationError, match="other holes"):
        nc.verify(job, nc.parse(bad, "b.csv"), pose_key=geometric_key(M))


def test_least_bounds_is_the_least_over_every_candidate():
    """The s1-pruned least bound of a pair's candidate moves is the plain minimum of them
    all (s1 is a part of every bound), on a dome's candidate pairs, some masked out."""
    from holeseq.costs.matrix import pair_bounds
    from holeseq.pipeline.configurations import least_bounds

    job = nc.parse(dome_program(40, 12), "d.mpf")
    cand = rotary_candidates(job, M, hole_poses(job, M))
    K = cand.poses.shape[1]
    nodes = cand.poses.reshape(-1, 5)
    rng = np.random.default_rng(0)
    a, b = rng.integers(0, 40, 300), rng.integers(0, 40, 300)
    ca, cb = np.divmod(np.arange(K * K), K)
    x, y = a[:, None] * K + ca[None], b[:, None] * K + cb[None]
    ok = (ca[None] < cand.count[a][:, None]) & (cb[None] < cand.count[b][:, None])
    ok[::7, 0] = False
    full = np.where(ok, pair_bounds(M, nodes, x, y, "tcp-great-circle"), np.inf).min(axis=1)
    got = least_bounds(M, nodes, x, y, ok, "tcp-great-circle")
    assert np.array_equal(got, full)
    s1 = np.where(ok, pair_bounds(M, nodes, x, y, "joint"), np.inf).min(axis=1)
    assert np.array_equal(least_bounds(M, nodes, x, y, ok, "joint"), s1)
    assert np.all(got >= s1) and np.any(got > s1)


@pytest.mark.parametrize("kind", ["thesis", "head-head"])
def test_one_branch_for_all_holes(kind):
    """`branches`: the tilting axis' sign the same for every hole (B on the B/C table, the
    second axis B on the C-then-B head-head), each hole's nearest of that sign."""
    from ..helpers import EXAMPLES

    m = M if kind == "thesis" else Machine.from_toml(EXAMPLES / "machine-head-head.toml")
    tilt = 0 if kind == "thesis" else 1
    rng = np.random.default_rng(13)
    rows = []
    for _ in range(25):
        th, ph = np.radians(rng.uniform(10, 45)), rng.uniform(-np.pi, np.pi)
        d = np.array([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)])
        r = m.rotary_for_direction(d)[0]
        rows.append([*(100.0 * d - [0.0, 0.0, 100.0]), *r])
    r1, r2 = (a.lower() for a in m.rotary_names)
    text = f"id,x,y,z,{r1},{r2}\n" + "".join(
        f"h{i},{','.join(f'{v:.9f}' for v in row)}\n" for i, row in enumerate(rows)
    )
    job = nc.parse(text, "h.csv", rotary=m.rotary_names)
    cand = rotary_candidates(job, m, hole_poses(job, m))
    assert cand.alternatives == 25
    plus, minus = cand.branches((0.0, 0.0), m.modulo)
    assert np.all(cand.choose(plus)[:, 3 + tilt] >= -1e-9)
    assert np.all(cand.choose(minus)[:, 3 + tilt] <= 1e-9)
    assert not np.array_equal(plus, minus)


def test_inspect_says_where_the_control_chooses(tmp_path, capsys):
    f = tmp_path / "v.mpf"
    f.write_text(vector_dome(12, 14))
    assert main(["inspect", str(f)]) == 0
    out = capsys.readouterr().out
    assert "12 hole(s) at rotary positions the control chooses" in out and "--write-axes" in out
    f.write_text(dome_program(12, 14))
    assert main(["inspect", str(f)]) == 0
    assert "the control chooses" not in capsys.readouterr().out
