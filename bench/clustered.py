"""Benchmark: `solve`'s lower bound on clustered parts at short budgets (issue 21's goal: a
bound within 1.5 % below the optimum at 3 s). Gaussian clusters of 50-200 points, 600-2000
points in all (seeded), open paths on Euclidean distances, as a part's holes: for each
instance and budget, the order's cost, the bound, the reported gap, and how far the bound lies
below a reference (the best order and the best bound of every run, the reference run's budget
long: the optimum lies between them, so "below the best" overstates the bound's distance from
the optimum by at most the reference's own gap). Prints JSON and a table.

Usage: python bench/clustered.py [--limits 1 3 10] [--reference-limit 30] [--instances ...]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

from holeseq.sequencing import solve
from holeseq.sequencing.lpbound import warm_up

TARGET_PCT = 1.5
# (points, clusters, seed): the 1200 points in 12 clusters among them
INSTANCES = {
    "c600-4": (600, 4, 1),
    "c1000-8": (1000, 8, 2),
    "c1200-12": (1200, 12, 3),
    "c2000-20": (2000, 20, 4),
}


def clustered(n: int, k: int, seed: int) -> np.ndarray:
    """``n`` points in ``k`` Gaussian clusters of 50-200 points each (sizes drawn, then
    scaled to sum to ``n``), centres uniform in a 1000 x 1000 square, spreads 10-40 [mm]:
    the Euclidean distance matrix, shape (n, n)."""
    rng = np.random.default_rng(seed)
    sizes = rng.integers(50, 201, k).astype(float)
    sizes = np.maximum(np.round(sizes * n / sizes.sum()), 1).astype(int)
    sizes[-1] += n - sizes.sum()
    centres = rng.uniform(0.0, 1000.0, (k, 2))
    spread = rng.uniform(10.0, 40.0, k)
    parts = zip(centres, spread, sizes, strict=True)
    pts = np.vstack([rng.normal(c, s, (m, 2)) for c, s, m in parts])
    return np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2))


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limits", type=float, nargs="+", default=[1.0, 3.0, 10.0])
    ap.add_argument("--reference-limit", type=float, default=30.0,
                    help="Budget [s] of the reference run (0: none).")  # fmt: skip
    ap.add_argument("--instances", nargs="+", default=list(INSTANCES), choices=list(INSTANCES))
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args(argv)
    warm_up()
    rows = []
    for name in args.instances:
        n, k, seed = INSTANCES[name]
        C = clustered(n, k, seed)
        runs = []
        for limit in args.limits:
            t0 = time.perf_counter()
            r = solve(C, "best", time_limit=limit, seed=0)
            runs.append((name, n, k, limit, r, time.perf_counter() - t0))
        results = [r for *_, r, _ in runs]
        if args.reference_limit > 0:
            results.append(solve(C, "best", time_limit=args.reference_limit, seed=0))
        best_cost = min(r.cost for r in results)
        best_bound = max(r.lower_bound for r in results)
        for name_, n_, k_, limit, r, wall in runs:
            rows.append({"instance": name_, "points": n_, "clusters": k_, "limit_s": limit,
                         "cost": r.cost, "bound": r.lower_bound, "gap_pct": 100.0 * r.gap,
                         "status": r.status.value, "wall_s": wall,
                         "best_cost": best_cost, "best_bound": best_bound,
                         "below_best_pct": 100.0 * (best_cost - r.lower_bound) / best_cost,
                         "reference_gap_pct": 100.0 * (best_cost - best_bound) / best_cost,
                         "within_target": bool(100.0 * (best_cost - r.lower_bound) / best_cost
                                               <= TARGET_PCT)})  # fmt: skip
    out = {"cores": os.cpu_count(), "threads": "numba default (all cores)",
           "target_pct": TARGET_PCT, "reference_limit_s": args.reference_limit,
           "rows": rows}  # fmt: skip
    print(json.dumps(out, indent=2))
    if not args.json_only:
        print(f"\nsolve on clustered parts, {os.cpu_count()} cores "
              f"(reference: best of all runs, {args.reference_limit:g} s)")  # fmt: skip
        print(f"{'instance':>9} {'limit':>6} {'cost':>10} {'bound':>10} {'gap %':>6} "
              f"{'below best %':>12} {'ref gap %':>9} {'wall':>6}")  # fmt: skip
        for r in rows:
            print(f"{r['instance']:>9} {r['limit_s']:>6.1f} {r['cost']:>10.1f} {r['bound']:>10.1f} "
                  f"{r['gap_pct']:>6.2f} {r['below_best_pct']:>12.2f} "
                  f"{r['reference_gap_pct']:>9.2f} {r['wall_s']:>6.1f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
