"""Benchmark: strategy s4 (time-optimal LP) — what each change to the thesis' formulation
bought, and the speed of a call, on the sample panel's moves.

Rows, each adding one change (see `holeseq.motion.topp`):
  thesis            eq. (4.39)/(4.40), w = 0 at the ends, time by eq. (4.43)
  rest ends         path reparameterised by a smooth step (w(0) free, no singular integral)
  + SLP             jerk rows linearised again around each solution until the time settles
  + true objective  each LP maximises -dT/dw, then a line search (time, not integral of w)
  default           + the s3 law as start / fallback where it is already (near-)optimal

Columns: total travel over the moves against s3 and against the joint-space bound s1
(below s1 is physically impossible), moves slower than s3, the worst peak/limit ratio on the
fine samples (before the final stretch), median and 95th percentile time per call.
Single-threaded (1 core). Usage: python bench/topp.py [--moves N] [--json-only]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from move import moves

from holeseq import Machine, make_path, travel_time
from holeseq.motion.topp import solve_topp

THESIS_S_PER_TRAJECTORY = 84.6842  # MATLAB + CVX, thesis Table 4.1

CONFIGS = {
    "thesis": dict(formulation="thesis"),
    "rest ends": dict(reparam="smoothstep", objective="area", slp_max=1),
    "+ SLP": dict(reparam="smoothstep", objective="area"),
    "+ true objective": dict(reparam="smoothstep"),
    "default": dict(),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=200)
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args()
    m = Machine.default()
    pairs = moves(args.moves)
    paths = [make_path(m, a, b) for a, b in pairs]
    t1 = np.array([travel_time(m, a, b, "s1") for a, b in pairs])
    t3 = np.array([travel_time(m, a, b, "s3") for a, b in pairs])
    solve_topp(paths[0], m.limits)  # warm-up (numba, HiGHS)
    rows = []
    for name, cfg in CONFIGS.items():
        d, el, peak = [], [], []
        for p in paths:
            t0 = time.perf_counter()
            r = solve_topp(p, m.limits, **cfg)
            el.append(time.perf_counter() - t0)
            d.append(r.duration)
            peak.append(r.info.get("peak_ratio", 1.0))
        d, el = np.array(d), np.array(el)
        moving = t3 > 0
        rows.append(
            {
                "config": name,
                "options": cfg,
                "total_vs_s3_pct": 100 * (d.sum() / t3.sum() - 1),
                "total_vs_s1_pct": 100 * (d.sum() / t1.sum() - 1),
                "moves_below_s1": int(np.sum(d[moving] < t1[moving] * (1 - 1e-9))),
                "moves_above_s3": int(np.sum(d[moving] > t3[moving] * (1 + 1e-9))),
                "worst_peak_ratio": float(np.max(peak)),
                "median_ms": 1e3 * float(np.median(el)),
                "p95_ms": 1e3 * float(np.percentile(el, 95)),
                "speedup_vs_thesis": THESIS_S_PER_TRAJECTORY / float(np.median(el)),
            }
        )
    out = {
        "benchmark": "topp",
        "moves": len(pairs),
        "cores_used": 1,
        "cpu_count": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "thesis_s_per_trajectory": THESIS_S_PER_TRAJECTORY,
        "rows": rows,
    }
    print(json.dumps(out, indent=2))
    if args.json_only:
        return
    print(
        f"\ns4 on {len(pairs)} sample-panel moves, 1 core "
        f"(thesis: {THESIS_S_PER_TRAJECTORY} s a move)"
    )
    print(
        f"{'config':<18}{'vs s3':>8}{'vs s1':>8}{'<s1':>5}{'>s3':>5}{'peak':>7}"
        f"{'median':>9}{'p95':>8}"
    )
    for r in rows:
        print(
            f"{r['config']:<18}{r['total_vs_s3_pct']:>+7.2f}%{r['total_vs_s1_pct']:>+7.2f}%"
            f"{r['moves_below_s1']:>5}{r['moves_above_s3']:>5}{r['worst_peak_ratio']:>7.3f}"
            f"{r['median_ms']:>7.1f}ms{r['p95_ms']:>6.1f}ms"
        )


if __name__ == "__main__":
    main()
