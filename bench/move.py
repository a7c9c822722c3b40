"""Benchmark: single hole-to-hole move timing (`travel_time`) per strategy.

Prints JSON and a short table. Single-threaded (1 core): one move at a time.
Usage: python bench/move.py [--moves N] [--json-only]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from holeseq import Machine, nc, travel_time
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import hole_poses

THESIS_S_PER_TRAJECTORY = {"s3": 0.1438}  # MATLAB, thesis section 5 / issue text


def moves(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """Consecutive and random hole pairs of the sample panel (real geometry)."""
    prog = nc.parse(panel_program(PanelSpec(holes=1500)), "panel.mpf")
    poses = hole_poses(prog, Machine.default())
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        if k % 2 == 0:  # neighbours in the planner's order: short moves
            i = int(rng.integers(0, len(poses) - 1))
            out.append((poses[i], poses[i + 1]))
        else:  # arbitrary pairs: what a time matrix asks for
            i, j = rng.choice(len(poses), 2, replace=False)
            out.append((poses[i], poses[j]))
    return out


def search_gap(m: Machine, pairs) -> dict:
    """How far the default s3 shape search is from a dense search on the same model."""
    from holeseq import make_path
    from holeseq.motion import kernels
    from holeseq.motion.timing import FP_ITERS, G_MIN, GRID_POINTS, SHAPE_TOL, STEP0

    gaps = []
    for p0, p1 in pairs:
        D = np.empty((3, GRID_POINTS, 5))
        kernels.path_grid(make_path(m, p0, p1).params, GRID_POINTS, D)
        lam = kernels.s3_shape(D, m.limits, FP_ITERS, STEP0, SHAPE_TOL, G_MIN)[2]
        ref = kernels.s3_dense(D, m.limits, 40)[2]
        gaps.append(lam / ref - 1 if ref > 0 else 0.0)
    g = np.array(gaps)
    return {"moves": len(g), "mean": float(g.mean()), "max": float(g.max())}


def bench(n: int) -> dict:
    m = Machine.default()
    pairs = moves(n)
    results = {}
    for strategy in ("s1", "s2", "s3"):
        travel_time(m, *pairs[0], strategy)  # compile / load the numba cache
        times = []
        for p0, p1 in pairs:
            t0 = time.perf_counter()
            travel_time(m, p0, p1, strategy)
            times.append(time.perf_counter() - t0)
        t = np.array(times)
        r = {
            "calls": len(t),
            "median_us": float(np.median(t) * 1e6),
            "p95_us": float(np.percentile(t, 95) * 1e6),
            "max_us": float(t.max() * 1e6),
        }
        if strategy in THESIS_S_PER_TRAJECTORY:
            r["thesis_s"] = THESIS_S_PER_TRAJECTORY[strategy]
            r["speedup_vs_thesis"] = THESIS_S_PER_TRAJECTORY[strategy] / float(np.median(t))
        results[strategy] = r
    results["s3"]["search_gap_vs_dense"] = search_gap(m, pairs[:200])
    return {
        "benchmark": "move",
        "cores_used": 1,
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "python": platform.python_version(),
        "path": "tcp-great-circle",
        "results": results,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--moves", type=int, default=2000)
    ap.add_argument("--json-only", action="store_true")
    a = ap.parse_args()
    out = bench(a.moves)
    print(json.dumps(out, indent=2))
    if not a.json_only:
        print(f"\nsingle-move timing, {out['cores_used']} core, {a.moves} panel moves")
        print(f"{'strategy':>8} {'median':>10} {'p95':>10} {'max':>10}  vs thesis")
        for s, r in out["results"].items():
            vs = f"{r['speedup_vs_thesis']:,.0f}x faster" if "speedup_vs_thesis" in r else ""
            if "search_gap_vs_dense" in r:
                gap = r["search_gap_vs_dense"]
                vs += f"; shape search {gap['mean']:.1e} mean / {gap['max']:.1e} max above dense"
            print(
                f"{s:>8} {r['median_us']:>8.1f}us {r['p95_us']:>8.1f}us {r['max_us']:>8.1f}us  {vs}"
            )


if __name__ == "__main__":
    main()
