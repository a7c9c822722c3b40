import itertools
import json
import re
import time

import numpy as np
import pytest

from holeseq import InputError, Machine, nc, travel_time
from holeseq.cli import main
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import approach_pose, hole_poses
from holeseq.pipeline import choose_timing, estimate, optimize

from ..helpers import DATA, TSPLIB, run

KEYS = {
    "holes", "groups", "strategy", "path", "original_travel_s", "optimized_travel_s",
    "reduction_pct", "lower_bound_s", "gap_pct", "firing_time_s", "original_cycle_s",
    "optimized_cycle_s", "time_optimal_travel_s", "matrix_s", "solve_s", "method", "verified",
    "output",
}  # fmt: skip


@pytest.fixture
def part(tmp_path):
    f = tmp_path / "part.mpf"
    f.write_text(panel_program(PanelSpec(holes=150, seed=1), name="PART"))
    return f


def test_end_to_end(capsys, part, tmp_path):
    out, js, rep = tmp_path / "opt.mpf", tmp_path / "s.json", tmp_path / "r.html"
    before = part.read_bytes()
    code, stdout, err = run(capsys, "optimize", part, "-o", out, "--time-limit", 3,
                            "--json", js, "--report", rep)  # fmt: skip
    assert code == 0, err
    assert part.read_bytes() == before  # the input is never touched
    s = json.loads(js.read_text())
    assert set(s) >= KEYS
    assert s["verified"] is True and s["output"] == str(out)
    assert s["holes"] == 150 and s["groups"] == 2
    assert (s["strategy"], s["path"]) == ("s3", "tcp-great-circle")
    assert s["optimized_travel_s"] <= s["original_travel_s"]
    assert s["lower_bound_s"] <= s["optimized_travel_s"]
    assert s["optimized_cycle_s"] == pytest.approx(s["optimized_travel_s"] + s["firing_time_s"])
    assert s["reduction_pct"] > 0
    # the output is the same job, and its order takes the time the summary says
    a, b = nc.read(part), nc.read(out)
    nc.verify(a, b)
    m = Machine.default()
    est = estimate(b, m)
    assert est["travel_s"] == pytest.approx(s["optimized_travel_s"], rel=1e-9)
    assert estimate(a, m)["travel_s"] == pytest.approx(s["original_travel_s"], rel=1e-9)
    assert "verified" in stdout


def test_report_is_self_contained(capsys, part, tmp_path):
    rep = tmp_path / "r.html"
    code, *_ = run(capsys, "optimize", part, "-o", tmp_path / "o.mpf", "--time-limit", 2,
                   "--report", rep, "--quiet")  # fmt: skip
    assert code == 0
    h = rep.read_text()
    # nothing is fetched: no script or style from elsewhere, no external image or link in
    # the page itself (plotly's bundled code mentions URLs in strings, but loads none)
    assert not re.search(r"<script[^>]*\bsrc=", h)
    markup = re.sub(r"<script[^>]*>.*?</script>", "", h, flags=re.S)
    assert not re.search(r"""(src|href)=["']https?://""", markup)
    import plotly

    # the library itself is embedded: its own version banner
    assert re.search(r"plotly\.js v\d+\.\d+\.\d+", h)
    assert plotly.offline.get_plotlyjs()[:2000] in h
    assert "Plotly.newPlot" in h and 'id="fig-3d"' in h and 'id="fig-moves"' in h
    assert 'id="static-png"' in h and "data:image/png;base64," in h
    for label in ("planner's order", "zig-zag", "nearest neighbour, eq. (5.2)",
                  "chained 2-opt", "lower bound", "Slowest moves", "verified"):  # fmt: skip
        assert label in h


def test_api_order_and_times(part):
    job = nc.read(part)
    m = Machine.default()
    res = optimize(job, m, time_limit=2, quiet=True)
    order = res.order
    assert sorted(order.tolist()) == list(range(job.n_holes))
    poses = hole_poses(job, m)
    walk = [poses[i] for i in order]
    start = approach_pose(job, m)[0]
    t = travel_time(m, start, walk[0]) + sum(
        travel_time(m, a, b) for a, b in itertools.pairwise(walk)
    )
    assert t == pytest.approx(res.summary()["optimized_travel_s"], rel=1e-9)


def test_start_and_end_holes(part):
    job = nc.read(part)
    m = Machine.default()
    g0, g1 = job.groups
    res = optimize(job, m, time_limit=1, start=f"hole:{g0[5] + 1}", end=f"hole:{g1[3] + 1}",
                   quiet=True)  # fmt: skip
    assert res.order[0] == g0[5] and res.order[-1] == g1[3]
    with pytest.raises(InputError, match="not in the first group"):
        optimize(job, m, time_limit=1, start=f"hole:{g1[0] + 1}", quiet=True)


def test_timing_follows_the_program():
    for head, expect in (("TRAORI\nORIWKS\n", ("s3", "tcp-great-circle")),
                         ("TRAORI\nORIAXES\n", ("s3", "tcp-axes-linear")),
                         ("TRAORI\nORIMKS\n", ("s3", "tcp-axes-linear")),
                         ("G90\n", ("s1", "joint"))):  # fmt: skip
        p = nc.parse(head + "G0 X0 Y0 Z0 B0 C0\nM64\nG0 X1 Y0 Z0 B0 C0\nM64\nM30\n", "p.mpf")
        assert choose_timing(p)[:2] == expect


def test_estimate_cli(capsys, part):
    code, out, _ = run(capsys, "estimate", part, "--json")
    d = json.loads(out)
    assert code == 0 and d["holes"] == 150
    assert d["cycle_s"] == pytest.approx(d["travel_s"] + d["firing_time_s"])
    code, out, _ = run(capsys, "estimate", part)
    assert code == 0 and "cycle" in out


def test_failure_leaves_no_output(capsys, tmp_path):
    f = tmp_path / "far.mpf"
    f.write_text("TRAORI\nG0 X0 Y0 Z0 B0 C0\nM64\nG0 X900 Y0 Z0 B0 C0\nM64\nM30\n")
    out = tmp_path / "o.mpf"
    code, _, err = run(capsys, "optimize", f, "-o", out)
    assert code == 2 and "beyond the max travel 500 mm" in err and ":4:" in err
    assert not out.exists()


def test_interrupt_writes_best_so_far(part, tmp_path, monkeypatch, capsys):
    import holeseq.pipeline.groups as opt

    real = opt.solve
    calls = []

    def interrupted(*a, **kw):
        r = real(*a, **{**kw, "time_limit": 0.2})
        calls.append(1)
        r.interrupted = True
        return r

    monkeypatch.setattr(opt, "solve", interrupted)
    out = tmp_path / "o.mpf"
    code, _, err = run(capsys, "optimize", part, "-o", out, "--quiet")
    assert code == 130 and "interrupted" in err and out.exists()
    assert len(calls) == 1  # the second group keeps the program's order
    nc.verify(nc.read(part), nc.read(out))


def test_interrupt_before_any_order(part, tmp_path, monkeypatch, capsys):
    import holeseq.pipeline.groups as opt

    def boom(*a, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(opt, "candidate_times", boom)
    monkeypatch.setattr(opt, "time_matrix", boom)
    out = tmp_path / "o.mpf"
    assert main(["optimize", str(part), "-o", str(out)]) == 130
    assert not out.exists() and "nothing written" in capsys.readouterr().err


def test_csv_hole_list(tmp_path, capsys):
    f = tmp_path / "h.csv"
    assert main(["sample", "panel", "--holes", "60", "-o", str(f)]) == 0
    out = tmp_path / "o.csv"
    code, _, err = run(capsys, "optimize", f, "-o", out, "--time-limit", 1, "--quiet")
    assert code == 0, err
    nc.verify(nc.read(f), nc.read(out))
    assert np.any(nc.read(out).ids != nc.read(f).ids)


def test_bench_thesis_small(capsys, monkeypatch):
    import holeseq.fixtures.thesis as th

    monkeypatch.setattr(th, "INSTANCES", ("pr76",) * 3)
    rows = th.run_thesis(TSPLIB, time_limit=0.5)
    assert [r["holes"] for r in rows] == [76, 76, 76]
    for r in rows:
        assert r["lower_bound"] <= r["best"] and r["lower_bound"] <= r["proposed"]
        assert r["best"] < r["nn"] and r["best"] < r["zigzag"]
    text = th.format_table(rows)
    assert "thesis (Concorde optimum)" in text and "-75.8" in text


def test_bench_thesis_reads_the_packaged_instances(capsys, tmp_path):
    """`holeseq bench thesis` needs no folder beside the package: its three TSPLIB parts are
    package data; a --data folder without them is a one-line error, exit 2."""
    from pathlib import Path

    import holeseq
    import holeseq.fixtures.thesis as th

    folder = th.find_tsplib()
    assert folder.is_relative_to(Path(holeseq.__file__).parent)
    assert all((folder / f"{n}.tsp").is_file() for n in ("pr136", "pr226", "pr439"))
    code, out, err = run(capsys, "bench", "thesis", "--data", tmp_path, "--time-limit", 0.1)
    assert code == 2 and out == ""
    assert err.strip().splitlines() == [
        f"holeseq: error: TSPLIB instance pr136.tsp not found in {str(tmp_path)!r} (--data "
        "names a folder holding pr136.tsp, pr226.tsp, pr439.tsp)"
    ]


def test_time_optimal_retime(capsys, part, tmp_path):
    """--time-optimal re-times the written order with s4: below the controller's s3 time,
    above the joint-space bound; the estimate with --strategy s4 agrees."""
    out, js, rep = tmp_path / "opt.mpf", tmp_path / "s.json", tmp_path / "r.html"
    code, stdout, err = run(capsys, "optimize", part, "-o", out, "--time-limit", 1,
                            "--json", js, "--report", rep, "--time-optimal")  # fmt: skip
    assert code == 0, err
    s = json.loads(js.read_text())
    assert 0 < s["time_optimal_travel_s"] < s["optimized_travel_s"]
    assert s["time_optimal_pct"] == pytest.approx(
        100 * (1 - s["time_optimal_travel_s"] / s["optimized_travel_s"])
    )
    assert "time-optimal trajectories (s4)" in stdout
    assert "time-optimal trajectory (s4)" in rep.read_text()
    m = Machine.default()
    b = nc.read(out)
    assert estimate(b, m, strategy="s4")["travel_s"] == pytest.approx(
        s["time_optimal_travel_s"], rel=1e-9
    )
    assert estimate(b, m, strategy="s1")["travel_s"] < s["time_optimal_travel_s"]


def test_large_groups_use_candidate_lists(monkeypatch, tmp_path, capsys):
    """Above FULL_MATRIX_LIMIT holes a group is searched on candidate lists (no n x n
    matrix): the job stays the same, is never slower, and the bound stays below."""
    import holeseq.pipeline.groups as groups
    import holeseq.pipeline.optimizer as opt
    from holeseq import candidate_times
    from holeseq.sequencing.sparse import sparse_search

    monkeypatch.setattr(groups, "FULL_MATRIX_LIMIT", 60)
    # compile the search's kernels first: a cold numba cache would spend the budget on it
    warm = np.column_stack([np.arange(12.0), np.zeros((12, 2)), np.full(12, 20.0), np.zeros(12)])
    for s_, p_ in (("s1", "joint"), ("s2", "tcp-great-circle")):
        c = candidate_times(Machine.default(), warm, k=4, strategy="s1", path="joint", quiet=True)
        sparse_search(c, 60.0, 0, strategy=s_, path=p_, initial=np.arange(12), max_kicks=2)
    f = tmp_path / "part.mpf"
    f.write_text(panel_program(PanelSpec(holes=300, seed=2), name="PART"))
    job = nc.read(f)
    res = opt.optimize(job, Machine.default(), time_limit=3, quiet=True)
    s = res.summary()
    assert s["optimized_travel_s"] < s["original_travel_s"]
    assert 0 < s["lower_bound_s"] <= s["optimized_travel_s"]
    out = tmp_path / "opt.mpf"
    nc.write(job, res.order, out)
    assert estimate(nc.read(out), Machine.default())["travel_s"] == pytest.approx(
        s["optimized_travel_s"], rel=1e-9
    )
    with pytest.raises(InputError, match="--end is not supported in a group of more than 60"):
        opt.optimize(job, Machine.default(), time_limit=1, quiet=True, end=f"hole:{len(res.order)}")


def test_groups_share_one_search_budget(monkeypatch, tmp_path):
    """The time limit is the whole search's: with 60 groups each gets its share of what the
    groups before it left (less a reserve for every group's fixed cost), never the whole limit
    again (the mechanism; the figures are bench/timelimit.py's). Groups sequenced one at a
    time here (no joint runs), as groups timed differently are."""
    import holeseq.pipeline.groups as groups
    import holeseq.pipeline.optimizer as opt

    monkeypatch.setattr(opt, "JOINT_LIMIT", 0)

    lines = ["TRAORI", "ORIWKS", "G0 X0 Y0 Z50 B0 C0"]
    rng = np.random.default_rng(0)
    for _ in range(60):
        for _ in range(18):
            x, y = rng.uniform(-50, 50, 2)
            lines += [f"G0 X{x:.3f} Y{y:.3f} Z0 B10 C0", "M64"]
        lines.append("G0 Z50")
    f = tmp_path / "groups.mpf"
    f.write_text("\n".join([*lines, "M30", ""]))
    budgets, took = [], []
    real = groups._search_group

    def spy(machine, nodes, start, end, method, time_limit, *a, **k):
        budgets.append(time_limit)
        t0 = time.perf_counter()
        out = real(machine, nodes, start, end, method, time_limit, *a, **k)
        took.append(time.perf_counter() - t0)
        return out

    monkeypatch.setattr(groups, "_search_group", spy)
    res = opt.optimize(nc.read(f), Machine.default(), time_limit=0.6, quiet=True)
    assert len(budgets) == 60 and res.summary()["groups"] == 60
    for g, b in enumerate(budgets):  # what is left, less the reserve, shared by the holes left
        left = 0.6 - sum(took[:g]) - opt.GROUP_OVERHEAD_S * (60 - g)
        assert b <= max(1e-3, left / (60 - g)) + 1e-4, g
    assert budgets[0] == pytest.approx((0.6 - 60 * opt.GROUP_OVERHEAD_S) / 60)  # not 0.6 / 60


def test_the_summary_says_what_stopped_the_search(tmp_path):
    """Groups small enough to be solved exactly stop by themselves: stopped_by "search", and
    the same order every run; a run the clock ended says "time-limit"."""
    f = tmp_path / "small.mpf"
    f.write_text(panel_program(PanelSpec(holes=24, seed=4), name="S"))
    job = nc.read(f)
    runs = [optimize(job, Machine.default(), time_limit=2, seed=1, quiet=True) for _ in range(2)]
    assert all(r.summary()["stopped_by"] == "search" for r in runs)
    assert np.array_equal(runs[0].order, runs[1].order)
    big = tmp_path / "big.mpf"
    big.write_text(panel_program(PanelSpec(holes=400, seed=4), name="B"))
    r = optimize(nc.read(big), Machine.default(), time_limit=0.3, method="chained-2opt",
                 quiet=True)  # fmt: skip
    assert r.summary()["stopped_by"] == "time-limit" and "time-limit" in r.summary()["status"]


def test_figures_of_the_written_order_when_the_search_was_slower():
    """Under LinuxCNC's timing the search's order of this program is slower than the
    planner's, so the planner's is written; the joint warnings and the s4 times describe the
    order written (they used to describe the one thrown away)."""
    from holeseq.pipeline.timing import joint_warnings

    job = nc.read(DATA / "programs" / "nx_two_tools.mpf")
    m = Machine.default()
    res = optimize(job, m, controller="linuxcnc", time_limit=0.5, quiet=True)
    assert np.array_equal(res.order, res.original_order)
    s = res.summary()
    assert s["optimized_travel_s"] == s["original_travel_s"]
    nodes = np.vstack([hole_poses(job, m), approach_pose(job, m)[0]])
    walk = np.r_[len(res.order), res.order]
    assert res.joint_limit_warnings == joint_warnings(res.machine, nodes, walk)


# two groups (M8 between: nothing pins group 1's end) where group 1's best end on its own is
# far from group 2 (found by a seeded search over random layouts: 5.11 s one group at a
# time, 4.61 s jointly)
JOINT_G1 = [(28, 10), (0, -19), (-16, -37), (-34, -39)]
JOINT_G2 = [(-26, 25), (11, 33), (0, 8)]


def _two_groups() -> str:
    lines = ["G0 X0 Y0 Z0 B0 C0"]
    for x, y in JOINT_G1:
        lines += [f"G0 X{x} Y{y} Z0 B0 C0", "M64"]
    lines.append("M8")
    for x, y in JOINT_G2:
        lines += [f"G0 X{x} Y{y} Z0 B0 C0", "M64"]
    return "\n".join([*lines, "M30", ""])


def test_groups_are_sequenced_jointly(monkeypatch, tmp_path):
    """Group 1 ends where the whole program gains: the written travel is the brute-force
    optimum over every order that keeps the groups one after another (the approach first),
    below what sequencing one group at a time writes; both bounds are below it, and the
    written program is the same job."""
    import holeseq.pipeline.optimizer as opt
    from holeseq import time_matrix

    f = tmp_path / "two.mpf"
    f.write_text(_two_groups())
    job = nc.read(f)
    m = Machine.default()
    assert len(job.groups) == 2 and not job.pinned_last
    nodes = np.vstack([hole_poses(job, m), approach_pose(job, m)[0]])
    T = time_matrix(m, nodes, "s1", "joint", quiet=True)
    n1, n = len(JOINT_G1), len(JOINT_G1) + len(JOINT_G2)
    best = min(
        T[np.r_[n, a, b][:-1], np.r_[n, a, b][1:]].sum()
        for a in itertools.permutations(range(n1))
        for b in itertools.permutations(range(n1, n))
    )
    res = optimize(job, m, time_limit=1.0, quiet=True)
    s = res.summary()
    assert s["optimized_travel_s"] == pytest.approx(best, rel=1e-12)
    assert s["lower_bound_s"] <= s["optimized_travel_s"] * (1 + 1e-9)
    assert sorted(res.order[:n1]) == list(range(n1))  # group 1 first, whole
    out = tmp_path / "opt.mpf"
    nc.write(job, res.order, out)
    nc.verify(job, nc.read(out))
    monkeypatch.setattr(opt, "JOINT_LIMIT", 0)  # one group at a time
    alone = opt.optimize(job, m, time_limit=1.0, quiet=True).summary()
    assert alone["optimized_travel_s"] > 1.05 * best
    # group 2's bound there holds from any of its holes, not only from where group 1 ended
    # (from there it would be above the optimum of the whole program: no bound at all)
    assert alone["lower_bound_s"] <= best * (1 + 1e-9)


def test_methods_that_order_by_position_take_one_group_at_a_time(tmp_path):
    """zigzag rows each group by its holes' coordinates: one run a group, each in order."""
    import holeseq.pipeline.optimizer as opt

    job = nc.parse(_two_groups(), "two.mpf")
    assert opt._runs(job, opt._setup(job, Machine.default(), None, None, None, "program",
                                     "free"), "zigzag") == [[0], [1]]  # fmt: skip
    assert opt._runs(job, opt._setup(job, Machine.default(), None, None, None, "program",
                                     "free"), "best") == [[0, 1]]  # fmt: skip
    res = optimize(job, Machine.default(), method="zigzag", quiet=True)
    assert sorted(res.order[: len(JOINT_G1)]) == list(range(len(JOINT_G1)))
