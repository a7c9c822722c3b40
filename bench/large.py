"""Benchmark: optimize on large sample panels (groups above FULL_MATRIX_LIMIT holes are
sequenced on candidate lists, no n x n matrix).

Prints JSON and a short table: holes, seconds end to end, candidate search and sequencing
time, travel before / after, the bound's gap, and the process' peak memory. Uses both cores
(numba threads, fast-tsp threads). Usage: python bench/large.py [--holes 20000] [--time-limit 30]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import time

from holeseq import Machine, nc
from holeseq.costs.matrix import FULL_MATRIX_LIMIT
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.pipeline.optimizer import optimize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--holes", type=int, nargs="+", default=[14000, 20000])
    ap.add_argument("--time-limit", type=float, default=30.0)
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args()
    m = Machine.default()
    rows = []
    for n in args.holes:
        job = nc.parse(panel_program(PanelSpec(holes=n)), f"panel{n}.mpf")
        t0 = time.perf_counter()
        res = optimize(job, m, time_limit=args.time_limit, quiet=True)
        el = time.perf_counter() - t0
        s = res.summary()
        rows.append({
            "holes": n,
            "groups": s["groups"],
            "largest_group": max(len(g) for g in job.groups),
            "elapsed_s": el,
            "matrix_s": s["matrix_s"],
            "solve_s": s["solve_s"],
            "original_travel_s": s["original_travel_s"],
            "optimized_travel_s": s["optimized_travel_s"],
            "reduction_pct": s["reduction_pct"],
            "gap_pct": s["gap_pct"],
        })  # fmt: skip
    out = {
        "benchmark": "large",
        "full_matrix_limit": FULL_MATRIX_LIMIT,
        "time_limit_s": args.time_limit,
        "cores_used": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "rows": rows,
    }
    print(json.dumps(out, indent=2))
    if args.json_only:
        return
    print(f"\noptimize on sample panels, {os.cpu_count()} cores, peak {out['peak_rss_mb']:.0f} MB")
    print(f"{'holes':>7}{'total s':>9}{'cand s':>8}{'seq s':>7}{'before s':>10}{'after s':>9}"
          f"{'saved':>7}{'gap':>7}")  # fmt: skip
    for r in rows:
        gap = f"{r['gap_pct']:.1f}%" if r["gap_pct"] is not None else "-"
        print(f"{r['holes']:>7}{r['elapsed_s']:>9.1f}{r['matrix_s']:>8.1f}{r['solve_s']:>7.1f}"
              f"{r['original_travel_s']:>10.1f}{r['optimized_travel_s']:>9.1f}"
              f"{r['reduction_pct']:>6.1f}%{gap:>7}")  # fmt: skip


if __name__ == "__main__":
    main()
