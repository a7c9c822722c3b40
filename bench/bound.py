"""Benchmark: lower bounds on TSPLIB (closed tours, TSPLIB rounding) against the known optima.

For each instance up to ``--max-n`` nodes (default 2000) and each budget: the subgradient
Held–Karp bound (`held_karp_bound`) and the cutting-plane LP bound (`lp_bound`: subtour, blossom
and comb rows, pricing over every edge, branch and bound below 400 nodes), both given the same
tour (`best`, 1 s) and its length as the upper cost; their gap below the optimum of
`optimal.csv` (the issue's target: within 1.5 % in a few seconds, never above). Prints JSON and
a table. The bounds run on one core (numba kernels and HiGHS' dual simplex are serial).

Usage: python bench/bound.py [--tsplib DIR] [--budgets 3] [--instances pr76 ...] [--max-n 2000]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import tsplib_data

from holeseq.sequencing import held_karp_bound, lp_bound, solve
from holeseq.sequencing.core import Problem
from holeseq.sequencing.lpbound import warm_up

TARGET_PCT = 1.5


def run(names, budgets, folder: Path, optima: dict) -> dict:
    warm_up()
    rows = []
    for name in names:
        D = tsplib_data.matrix(folder, name)
        opt = optima[name][1]
        r = solve(D, "best", time_limit=1.0, closed=True, bound=False)
        problem = Problem(C=D, closed=True)
        tour = problem.order_to_tour(r.order)
        for b in budgets:
            for label in ("held-karp", "lp"):
                t0 = time.perf_counter()
                if label == "lp":
                    lb = lp_bound(problem, tour, upper=r.cost, time_limit=b)
                else:
                    lb = held_karp_bound(problem, r.cost, b)
                el = time.perf_counter() - t0
                rows.append({"instance": name, "n": len(D), "budget_s": b, "bound": label,
                             "value": lb, "gap_pct": 100 * (1 - lb / opt),
                             "valid": bool(lb <= opt), "elapsed_s": el,
                             "tour_gap_pct": 100 * (r.cost / opt - 1)})  # fmt: skip
    return {"benchmark": "bound", "cores": os.cpu_count(), "bound_threads": 1,
            "target_pct": TARGET_PCT, "results": rows}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    tsplib_data.add_option(ap)
    ap.add_argument("--budgets", type=float, nargs="*", default=[3.0])
    ap.add_argument("--instances", nargs="*", default=None)
    ap.add_argument("--max-n", type=int, default=2000)
    a = ap.parse_args()
    optima = tsplib_data.optima(a.tsplib)
    names = a.instances or [k for k, (n, _) in optima.items() if n <= a.max_n]
    out = run(names, a.budgets, a.tsplib, optima)
    print(json.dumps(out, indent=2))
    print(f"\nTSPLIB lower bounds; {out['bound_threads']} thread of {out['cores']} cores")
    head = ("instance", "n", "budget", "bound", "gap %", "s", "valid")
    print("{:>9} {:>5} {:>6} {:>10} {:>7} {:>6} {:>5}".format(*head))
    for r in out["results"]:
        print(f"{r['instance']:>9} {r['n']:>5} {r['budget_s']:>6g} {r['bound']:>10} "
              f"{r['gap_pct']:>7.3f} {r['elapsed_s']:>6.2f} {r['valid']!s:>5}")  # fmt: skip
    for b in a.budgets:
        for label in ("held-karp", "lp"):
            sel = [r for r in out["results"] if r["budget_s"] == b and r["bound"] == label]
            ok = sum(r["gap_pct"] <= TARGET_PCT for r in sel)
            worst = max(sel, key=lambda r: r["gap_pct"])
            print(f"budget {b:g} s, {label}: {ok}/{len(sel)} within {TARGET_PCT} %, worst "
                  f"{worst['instance']} {worst['gap_pct']:.2f} %, all valid: "
                  f"{all(r['valid'] for r in sel)}, median "
                  f"{np.median([r['elapsed_s'] for r in sel]):.2f} s")  # fmt: skip


if __name__ == "__main__":
    main()
