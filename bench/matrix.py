"""Benchmark: the time matrix at scale (`holeseq.time_matrix`, `candidate_times`).

For n holes of the sample panel: seconds per strategy, pairs/s, the speed-up over the thesis'
0.1438 s per s3 pair (MATLAB), memory (the result's size and the process' peak RSS; no
tracemalloc, which slows numba's allocations), and the worker threads used. Prints JSON and a
table. Usage: python bench/matrix.py [--sizes 500 1500 5000] [--strategies s1 s2 s3]
[--candidates 20000]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import numpy as np

from holeseq import Machine, nc
from holeseq.costs.matrix import candidate_times, threads, time_matrix
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import hole_poses

THESIS_S_PER_PAIR = 0.1438


def panel(n: int) -> np.ndarray:
    return hole_poses(nc.parse(panel_program(PanelSpec(holes=n)), "panel.mpf"), Machine.default())


def warm(m: Machine) -> None:
    p = panel(20)
    for s in ("s1", "s2", "s3"):
        time_matrix(m, p, s, quiet=True)
    candidate_times(m, p, k=3, quiet=True)


def run(sizes, strategies, cand_n, k) -> dict:
    m = Machine.default()
    warm(m)
    rows = []
    for n in sizes:
        p = panel(n)
        pairs = n * (n - 1) // 2
        for s in strategies:
            t0 = time.perf_counter()
            T = time_matrix(m, p, s, quiet=True)
            el = time.perf_counter() - t0
            peak = T.nbytes  # the result; the loops work in fixed-size chunks beside it
            rows.append(
                {
                    "task": "matrix",
                    "holes": n,
                    "strategy": s,
                    "seconds": el,
                    "pairs": pairs,
                    "pairs_per_s": pairs / el,
                    "speedup_vs_thesis": THESIS_S_PER_PAIR * pairs / el,
                    "result_mb": peak / 2**20,
                    "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                }
            )
    if cand_n:
        p = panel(cand_n)
        t0 = time.perf_counter()
        c = candidate_times(m, p, k=k, quiet=True)
        el = time.perf_counter() - t0
        peak = c.neighbors.nbytes + c.times.nbytes
        rows.append(
            {
                "task": f"candidates k={k}",
                "holes": cand_n,
                "strategy": "s3",
                "seconds": el,
                "pairs": c.evaluated,
                "pairs_per_s": c.evaluated / el,
                "speedup_vs_thesis": THESIS_S_PER_PAIR * c.evaluated / el,
                "result_mb": peak / 2**20,
                "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            }
        )
    return {
        "benchmark": "matrix",
        "threads": threads(),
        "cpu_count": os.cpu_count(),
        "max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "results": rows,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="*", default=[500, 1500, 5000])
    ap.add_argument("--strategies", nargs="*", default=["s1", "s2", "s3"])
    ap.add_argument("--candidates", type=int, default=20000, help="holes; 0 to skip")
    ap.add_argument("-k", type=int, default=10)
    a = ap.parse_args()
    out = run(a.sizes, a.strategies, a.candidates, a.k)
    print(json.dumps(out, indent=2))
    print(f"\ntime matrix, {out['threads']} threads on {out['cpu_count']} cores")
    print(f"{'task':>16} {'holes':>6} {'strat':>5} {'seconds':>9} {'pairs/s':>11} "
          f"{'vs thesis':>11} {'RSS MB':>8}")  # fmt: skip
    for r in out["results"]:
        print(
            f"{r['task']:>16} {r['holes']:>6} {r['strategy']:>5} {r['seconds']:>9.2f} "
            f"{r['pairs_per_s']:>11,.0f} {r['speedup_vs_thesis']:>10,.0f}x {r['max_rss_mb']:>8.0f}"
        )


if __name__ == "__main__":
    main()
