"""Benchmark: sequencers on TSPLIB (closed tours, TSPLIB rounding) against the known optima.

For each instance and time budget: `best`, the thesis' `chained-2opt`, OR-Tools' guided local
search at the same budget (if `ortools` is installed; Apache-2.0, not a dependency) and LKH via
`elkai` (only if installed; not licensed for commercial use, never a dependency); the gap to
the optimum of `optimal.csv`, and the Held–Karp bound's gap below it. Prints JSON and a table.

Usage: python bench/tsplib.py [--tsplib DIR] [--budgets 1 3 10] [--instances pr76 ...] [--all]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import tsplib_data

from holeseq.sequencing import solve

DEFAULT = ["pr76", "kroA100", "ch150", "a280", "pcb442", "rat783", "pr1002", "nrw1379",
           "d2103", "pcb3038", "rl5915"]  # fmt: skip


def ortools_tour(D: np.ndarray, seconds: float) -> list[int] | None:
    try:
        from ortools.constraint_solver import pywrapcp, routing_enums_pb2
    except ImportError:
        return None
    n = len(D)
    manager = pywrapcp.RoutingIndexManager(n, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    Di = D.astype(np.int64)

    def dist(i, j):
        return int(Di[manager.IndexToNode(i), manager.IndexToNode(j)])

    cb = routing.RegisterTransitCallback(dist)
    routing.SetArcCostEvaluatorOfAllVehicles(cb)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(int(seconds * 1000))
    sol = routing.SolveWithParameters(params)
    if sol is None:
        return None
    idx, tour = routing.Start(0), []
    while not routing.IsEnd(idx):
        tour.append(manager.IndexToNode(idx))
        idx = sol.Value(routing.NextVar(idx))
    return tour


def elkai_tour(D: np.ndarray, seconds: float) -> list[int] | None:
    try:
        import elkai
    except ImportError:
        return None
    return elkai.DistanceMatrix(D.astype(int).tolist()).solve_tsp(runs=max(1, int(seconds)))[:-1]


def tour_len(D, t) -> float:
    t = np.asarray(t)
    return float(D[t, np.roll(t, -1)].sum())


def run(names, budgets, folder: Path) -> dict:
    optima = tsplib_data.optima(folder)
    rows = []
    warm = tsplib_data.matrix(folder, "pr76")
    solve(warm, "best", time_limit=0.5, closed=True)
    solve(warm, "chained-2opt", time_limit=0.5, closed=True)
    for name in names:
        D = tsplib_data.matrix(folder, name)
        opt = optima[name][1]
        for b in budgets:
            for method in ("best", "chained-2opt"):
                r = solve(D, method, time_limit=b, closed=True)
                rows.append({"instance": name, "n": len(D), "budget_s": b, "method": method,
                             "length": r.cost, "gap_pct": 100 * (r.cost / opt - 1),
                             "bound_gap_pct": 100 * (1 - r.lower_bound / opt),
                             "elapsed_s": r.elapsed_s})  # fmt: skip
            for label, fn in (("ortools-gls", ortools_tour), ("lkh-elkai", elkai_tour)):
                t0 = time.perf_counter()
                tour = fn(D, b)
                if tour is None:
                    continue
                length = tour_len(D, tour)
                rows.append({"instance": name, "n": len(D), "budget_s": b, "method": label,
                             "length": length, "gap_pct": 100 * (length / opt - 1),
                             "bound_gap_pct": None,
                             "elapsed_s": time.perf_counter() - t0})  # fmt: skip
    return {"benchmark": "tsplib", "cores": os.cpu_count(), "best_threads": 2,
            "chained_2opt_threads": 1, "results": rows}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    tsplib_data.add_option(ap)
    ap.add_argument("--budgets", type=float, nargs="*", default=[1.0, 3.0, 10.0])
    ap.add_argument("--instances", nargs="*", default=None)
    ap.add_argument("--all", action="store_true")
    a = ap.parse_args()
    names = a.instances or DEFAULT
    if a.all:
        names = list(tsplib_data.optima(a.tsplib))
    out = run(names, a.budgets, a.tsplib)
    print(json.dumps(out, indent=2))
    print(f"\nTSPLIB closed tours; best uses {out['best_threads']} threads, chained-2opt 1; "
          f"{out['cores']} cores")  # fmt: skip
    head = ("instance", "n", "budget", "method", "gap %", "bound %", "s")
    print("{:>9} {:>5} {:>6} {:>13} {:>7} {:>8} {:>6}".format(*head))
    for r in out["results"]:
        bg = "" if r["bound_gap_pct"] is None else f"{r['bound_gap_pct']:.2f}"
        print(f"{r['instance']:>9} {r['n']:>5} {r['budget_s']:>6g} {r['method']:>13} "
              f"{r['gap_pct']:>7.3f} {bg:>8} {r['elapsed_s']:>6.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
