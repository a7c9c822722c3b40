"""Benchmark: whole programs run by LinuxCNC 2.9 against `holeseq estimate --controller
linuxcnc` (issue: the cycle time within 0.5 %).

Reads the recordings in tests/data/linuxcnc (run-<name>.ngc and run-<name>.csv.gz: the
planner's order and the optimized one of a 150-hole panel on the B/C table, M64/M65 gates, the
planner's with synchronized M62/M63, and a panel on the A/C table); with ``--record`` (needs
Debian's linuxcnc-uspace) runs them in LinuxCNC again first, headless (about 2.5 min each,
LinuxCNC's own real time). The estimate is single-threaded (1 core). Prints JSON and a short table.
Usage: python bench/linuxcnc_program.py [--record] [--json-only]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

from holeseq import nc
from holeseq.machine import read_ini
from holeseq.validation import compare_run

ROOT = Path(__file__).parents[1]
DATA = ROOT / "tests" / "data" / "linuxcnc"
TOOLS = ROOT / "tools" / "linuxcnc"
RUNS = {"planner": "holeseq-xyzbc.ini", "opt": "holeseq-xyzbc.ini", "sync": "holeseq-xyzbc.ini",
        "ac": "holeseq-xyzac.ini"}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help="run the programs in LinuxCNC first")
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args()
    where = DATA
    if args.record:
        where = Path(tempfile.mkdtemp(prefix="holeseq-bench-"))
        for n, ini in RUNS.items():
            cmd = ["/usr/bin/python3", str(TOOLS / "record.py"), "--program",
                   str(DATA / f"run-{n}.ngc"), "--name", f"run-{n}", "--out", str(where),
                   "--ini", ini]  # fmt: skip
            r = subprocess.run(cmd, capture_output=True, text=True)
            if r.returncode:
                sys.exit(r.stdout + r.stderr)
    rows = []
    for n, ini in RUNS.items():
        m = read_ini(TOOLS / ini)
        job = nc.read(DATA / f"run-{n}.ngc", rotary=m.rotary_names)
        r = compare_run(job, m, where / f"run-{n}.csv.gz")
        rows.append({"program": n, "machine": m.name, "holes": r.holes,
                     "measured_s": round(r.measured_s, 3),
                     "estimated_s": round(r.estimated_s, 3), "error_pct": round(r.error_pct, 3),
                     "error_without_between_blocks_pct": round(r.error_without_blocks_pct, 3),
                     "between_blocks_s": round(r.between_blocks_s, 3),
                     "move_error_mean_ms": round(r.move_error_mean_ms, 3),
                     "move_error_max_ms": round(r.move_error_max_ms, 3)})  # fmt: skip
    out = {"cores": 1, "cpu_count": os.cpu_count(), "python": platform.python_version(),
           "recorded_now": bool(args.record), "rows": rows}  # fmt: skip
    print(json.dumps(out, indent=2))
    if args.json_only:
        return
    print("\nwhole programs in LinuxCNC 2.9 (sim) vs estimate --controller linuxcnc")
    print(f"{'program':>8} {'holes':>5} {'measured':>9} {'estimate':>9} {'error':>7} "
          f"{'no-gaps':>8} {'move max':>8}")  # fmt: skip
    for r in rows:
        no_gaps = r["error_without_between_blocks_pct"]
        print(f"{r['program']:>8} {r['holes']:>5} {r['measured_s']:>8.2f}s "
              f"{r['estimated_s']:>8.2f}s {r['error_pct']:>6.2f}% "
              f"{no_gaps:>7.2f}% {r['move_error_max_ms']:>6.2f}ms")  # fmt: skip


if __name__ == "__main__":
    main()
