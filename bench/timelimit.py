"""Benchmark: does `optimize` keep its --time-limit? The search time (`solve_s`) against the
limit, on parts with few and many groups, and every stage's seconds (read, matrices, search,
write). The issue's target: search within max(5 %, 0.2 s) of the limit, whatever the number
of groups. Prints JSON and a table.

Usage: python bench/timelimit.py [--limits 1 3] [--groups 2 60 300]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from holeseq import Machine, nc
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.pipeline.optimizer import optimize


def grouped_part(groups: int, per_group: int, seed: int = 0) -> str:
    """A program of ``groups`` groups of ``per_group`` holes, a retract between groups."""
    rng = np.random.default_rng(seed)
    lines = ["TRAORI", "ORIWKS", "G0 X0 Y0 Z50 B0 C0"]
    for _ in range(groups):
        for _ in range(per_group):
            x, y = rng.uniform(-100, 100, 2)
            b, c = rng.uniform(0, 40), rng.uniform(-180, 180)
            lines += [f"G0 X{x:.3f} Y{y:.3f} Z0 B{b:.2f} C{c:.2f}", "M64", "G4 F0.1", "M65"]
        lines.append("G0 Z50")
    return "\n".join([*lines, "M30", ""])


def run(limits, group_counts) -> dict:
    m = Machine.default()
    parts = {"panel-1500 (2 groups)": panel_program(PanelSpec(holes=1500, seed=0), name="P")}
    for g in group_counts:
        if g > 2:
            parts[f"{g} groups x 20"] = grouped_part(g, 20)
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for name, text in parts.items():
            f = Path(d) / "part.mpf"
            f.write_text(text)
            for limit in limits:
                t0 = time.perf_counter()
                job = nc.read(f)
                read_s = time.perf_counter() - t0
                res = optimize(job, m, time_limit=limit, quiet=True)
                tw = time.perf_counter()
                nc.render(job, res.order)
                write_s = time.perf_counter() - tw
                s = res.summary()
                over = s["solve_s"] - limit
                rows.append({"part": name, "holes": s["holes"], "groups": s["groups"],
                             "limit_s": limit, "search_s": s["solve_s"], "over_s": over,
                             "within_target": bool(over <= max(0.05 * limit, 0.2)),
                             "read_s": read_s, "matrix_s": s["matrix_s"], "write_s": write_s,
                             "wall_s": time.perf_counter() - t0, "gap_pct": s["gap_pct"],
                             "travel_s": s["optimized_travel_s"]})  # fmt: skip
    return {"benchmark": "timelimit", "cores": os.cpu_count(), "results": rows}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--limits", type=float, nargs="*", default=[1.0, 3.0])
    ap.add_argument("--groups", type=int, nargs="*", default=[2, 60, 300])
    a = ap.parse_args()
    optimize(
        nc.parse(grouped_part(2, 20), "warm.mpf"), Machine.default(), time_limit=0.5, quiet=True
    )  # fmt: skip  (compile first: a cold cache is not the search's time)
    out = run(a.limits, a.groups)
    print(json.dumps(out, indent=2))
    print(f"\noptimize --time-limit kept? ({out['cores']} cores)")
    print(f"{'part':>22} {'limit':>6} {'search':>7} {'over':>6} {'ok':>3} {'read':>5} "
          f"{'matrix':>6} {'write':>5} {'wall':>6} {'gap %':>6}")  # fmt: skip
    for r in out["results"]:
        gap = "" if r["gap_pct"] is None else f"{r['gap_pct']:.2f}"
        ok = "yes" if r["within_target"] else "NO"
        print(f"{r['part']:>22} {r['limit_s']:>6g} {r['search_s']:>7.2f} {r['over_s']:>+6.2f} "
              f"{ok:>3} {r['read_s']:>5.2f} {r['matrix_s']:>6.2f} {r['write_s']:>5.2f} "
              f"{r['wall_s']:>6.2f} {gap:>6}")  # fmt: skip


if __name__ == "__main__":
    main()
