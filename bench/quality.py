"""Benchmark: what `optimize` writes and proves at each time limit. For the bundled panel and
two more sample parts: the exact travel of the written order, the lower bound, the reported
gap, the gap to a reference (the best order any run here found, with ``best`` on the full exact
matrix of the whole part where that is affordable, with its bound on that matrix), wall time
and each stage's seconds: issue 21's goals (gap <= 0.3 % at 10 s, demo <= 20 s warm). Prints
JSON and a table.

Usage: python bench/quality.py [--limits 1 3 10 30 auto] [--parts panel ring small] [--reference]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from holeseq import Machine, nc
from holeseq.costs import time_matrix
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import approach_pose, hole_poses
from holeseq.pipeline import optimize
from holeseq.sequencing import solve

ROOT = Path(__file__).resolve().parents[1]
# the bundled part, and two more: a denser panel of other angle families, a small one
PARTS = {
    "panel": lambda: (ROOT / "examples" / "panel.mpf").read_text(),
    "ring": lambda: panel_program(
        PanelSpec(holes=1200, radius=250.0, arc_deg=80.0, length=120.0, seed=3,
                  families=((20.0, 60.0, 0.2), (40.0, -20.0, 0.3), (10.0, 0.0, 0.1))),
        name="RING"),
    "small": lambda: panel_program(PanelSpec(holes=300, seed=5), name="SMALL"),
}  # fmt: skip
REFERENCE_LIMIT = 2500  # holes: the full exact s3 matrix is affordable below it


def reference(job, machine, seconds: float) -> tuple[float, float] | None:
    """Travel [s] of ``best`` on the full exact s3 matrix of every hole (the approach first),
    the groups kept in order (`solve`'s clusters), and its lower bound on that matrix; None
    for parts too large."""
    poses = hole_poses(job, machine)
    if poses.shape[0] > REFERENCE_LIMIT:
        return None
    a = approach_pose(job, machine)
    members = np.concatenate(job.groups)
    labels = np.repeat(np.arange(len(job.groups)), [len(g) for g in job.groups])
    nodes = poses[members]
    start = None
    if a is not None:
        nodes, labels, start = np.vstack([nodes, a[0]]), np.r_[labels, 0], len(members)
    C = time_matrix(machine, nodes, "s3", quiet=True)
    r = solve(C, "best", time_limit=seconds, start=start, clusters=labels)
    return r.cost, r.lower_bound


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limits", nargs="+", default=["1", "3", "10", "30", "auto"],
                    help="Time limits [s]; auto: optimize's default for the part.")  # fmt: skip
    ap.add_argument("--parts", nargs="+", default=list(PARTS), choices=list(PARTS))
    ap.add_argument("--reference", action="store_true",
                    help="Also the exact-matrix reference (slow: its matrix, 60 s).")  # fmt: skip
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args(argv)
    m = Machine.from_toml(ROOT / "examples" / "machine.toml")
    rows = []
    for name in args.parts:
        job = nc.parse(PARTS[name](), f"{name}.mpf")
        ref, ref_lb = (reference(job, m, 60.0) if args.reference else None) or (None, None)
        for limit in (None if x == "auto" else float(x) for x in args.limits):
            t0 = time.perf_counter()
            res = optimize(job, m, time_limit=limit, quiet=True)
            nc.render(job, res.order)  # written and verified, as the CLI does
            wall = time.perf_counter() - t0
            s = res.summary()
            rows.append({"part": name, "holes": s["holes"], "groups": s["groups"],
                         "limit_s": s["time_limit_s"], "auto": limit is None,
                         "travel_s": s["optimized_travel_s"],
                         "planner_s": s["original_travel_s"], "bound_s": s["lower_bound_s"],
                         "gap_pct": s["gap_pct"], "reference_s": ref, "reference_bound_s": ref_lb,
                         "wall_s": wall, "matrix_s": s["matrix_s"], "search_s": s["solve_s"],
                         "bound_time_s": s["bound_s"], "stopped_by": s["stopped_by"]})  # fmt: skip
    best = {}
    for r in rows:
        known = [x for x in (r["travel_s"], r["reference_s"]) if x is not None]
        best[r["part"]] = min([best.get(r["part"], np.inf), *known])
    for r in rows:
        r["to_best_pct"] = 100.0 * (r["travel_s"] - best[r["part"]]) / best[r["part"]]
    out = {"cores": os.cpu_count(), "threads": "numba default (all cores)", "rows": rows}
    print(json.dumps(out, indent=2))
    if not args.json_only:
        print(f"\noptimize quality, {os.cpu_count()} cores")
        print(f"{'part':>6} {'holes':>6} {'limit':>6} {'travel':>9} {'bound':>9} {'gap %':>6} "
              f"{'to best %':>9} {'wall':>6}")  # fmt: skip
        for r in rows:
            gap = "-" if r["gap_pct"] is None else f"{r['gap_pct']:.2f}"
            lim = f"{r['limit_s']:.1f}" + ("a" if r["auto"] else "")
            print(f"{r['part']:>6} {r['holes']:>6} {lim:>6} {r['travel_s']:>9.2f} "
                  f"{r['bound_s']:>9.2f} {gap:>6} {r['to_best_pct']:>9.3f} "
                  f"{r['wall_s']:>6.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
