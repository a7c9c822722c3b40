"""Reproduce the thesis' section 5.3 (Table 5.4): TSPLIB instances made 5-axis parts, timed with
s3 under the Table 5.3 limits, sequenced by zig-zag, nearest neighbour, chained 2-opt and
`best`, against the lower bound of `holeseq.sequencing.lower_bound`."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from .errors import InputError
from .machine import Machine
from .matrix import time_matrix
from .sequencing import solve
from .tsplib import read_tsplib

__all__ = ["THESIS_TABLE_5_4", "find_tsplib", "run_thesis"]

# The thesis' parts had 136, 237 and 436 holes; the TSPLIB instances nearest in size.
INSTANCES = ("pr136", "pr226", "pr439")
THESIS_TABLE_5_4 = {
    # part: (zig-zag, NN, proposed, optimal) [s] and % differences of the proposed method
    1: {"holes": 136, "zigzag": 472.122, "nn": 133.55, "proposed": 114.338, "optimal": 114.278,
        "vs_zigzag": -75.8, "vs_nn": -14.4, "vs_optimal": 0.5},
    2: {"holes": 237, "zigzag": 1267.182, "nn": 310.488, "proposed": 242.262, "optimal": 240.678,
        "vs_zigzag": -80.9, "vs_nn": -22.0, "vs_optimal": 0.7},
    3: {"holes": 436, "zigzag": 2188.868, "nn": 504.124, "proposed": 392.852, "optimal": 386.038,
        "vs_zigzag": -82.1, "vs_nn": -22.1, "vs_optimal": 1.7},
}  # fmt: skip


def find_tsplib(folder: str | Path | None = None) -> Path:
    """The TSPLIB folder: ``folder`` when given, else the package's own copy of the three
    instances (``holeseq/data/tsplib``), which a plain ``pip install`` carries."""
    if folder is None:
        return Path(str(resources.files("holeseq").joinpath("data/tsplib")))
    path = Path(folder)
    missing = [n for n in INSTANCES if not (path / f"{n}.tsp").is_file()]
    if missing:
        raise InputError(
            f"TSPLIB instance {missing[0]}.tsp not found in {str(path)!r} (--data names a folder "
            f"holding {', '.join(n + '.tsp' for n in INSTANCES)})"
        )
    return path


def part_from_tsplib(xy: np.ndarray, seed: int, size: float = 200.0) -> np.ndarray:
    """A 5-axis part from 2-D TSPLIB points: scaled to ``size`` mm, random z, b, c (seeded),
    as the thesis adds random Z, B, C. Poses (n, 5) [mm, deg]."""
    rng = np.random.default_rng(seed)
    p = xy - xy.mean(axis=0)
    p = p * (size / max(float(np.ptp(p, axis=0).max()), 1e-9))
    n = len(p)
    z = rng.uniform(-5.0, 5.0, n)
    b = rng.uniform(0.0, 45.0, n)
    c = rng.uniform(-180.0, 180.0, n)
    return np.column_stack([p, z, b, c])


def run_thesis(
    folder: str | Path | None = None,
    time_limit: float = 10.0,
    seed: int = 0,
    quiet: bool = True,
) -> list[dict]:
    """Rows of our Table 5.4 (open paths, free start), one per part."""
    folder = find_tsplib(folder)
    m = Machine.default()
    rows = []
    for k, name in enumerate(INSTANCES, 1):
        _, xy = read_tsplib(folder / f"{name}.tsp")
        poses = part_from_tsplib(xy, seed + k)
        T = time_matrix(m, poses, "s3", quiet=quiet)
        res = {}
        res["zigzag"] = solve(T, "zigzag", poses=poses, time_limit=1.0, bound=False)
        res["nn"] = solve(T, "nn-distance", poses=poses, machine=m, time_limit=1.0, bound=False)
        res["proposed"] = solve(T, "chained-2opt", time_limit=time_limit, seed=seed)
        res["best"] = solve(T, "best", time_limit=time_limit, seed=seed)
        lb = max(r.lower_bound for r in res.values() if np.isfinite(r.lower_bound))
        row = {"part": k, "instance": name, "holes": len(poses), "lower_bound": lb}
        for key, r in res.items():
            row[key] = r.cost
        prop = row["proposed"]
        row["vs_zigzag"] = 100 * (prop - row["zigzag"]) / row["zigzag"]
        row["vs_nn"] = 100 * (prop - row["nn"]) / row["nn"]
        row["vs_best"] = 100 * (prop - row["best"]) / row["best"]
        row["proposed_vs_bound"] = 100 * (prop - lb) / lb
        row["best_vs_bound"] = 100 * (row["best"] - lb) / lb
        rows.append(row)
    return rows


def format_table(rows: list[dict]) -> str:
    """Table 5.4's layout, ours beside the thesis'."""
    out = [
        "Table 5.4 reproduced: travel time [s] per sequencing method, and the proposed method's "
        "% difference (eq. 5.3)",
        f"{'part':>4} {'holes':>5} {'zig-zag':>9} {'NN':>8} {'proposed':>9} {'best':>8} "
        f"{'bound':>8} | {'vs ZZ':>6} {'vs NN':>6} {'vs best':>7} {'vs bnd':>6}",
    ]
    for r in rows:
        t = THESIS_TABLE_5_4[r["part"]]
        out.append(
            f"{r['part']:>4} {r['holes']:>5} {r['zigzag']:>9.2f} {r['nn']:>8.2f} "
            f"{r['proposed']:>9.2f} {r['best']:>8.2f} {r['lower_bound']:>8.2f} | "
            f"{r['vs_zigzag']:>6.1f} {r['vs_nn']:>6.1f} {r['vs_best']:>7.2f} "
            f"{r['proposed_vs_bound']:>6.2f}"
        )
        out.append(
            f"{'':>4} {t['holes']:>5} {t['zigzag']:>9.2f} {t['nn']:>8.2f} {t['proposed']:>9.2f} "
            f"{'':>8} {t['optimal']:>8.2f} | {t['vs_zigzag']:>6.1f} {t['vs_nn']:>6.1f} "
            f"{'':>7} {t['vs_optimal']:>6.1f}   <- thesis (Concorde optimum)"
        )
    out += [
        "",
        "Where and why the numbers differ:",
        "- The parts: the thesis' exact parts (136, 237, 436 holes) and random Z, B, C are not",
        "  published; ours are TSPLIB pr136, pr226, pr439 scaled to 200 mm with seeded random",
        "  z in [-5, 5] mm, b in [0, 45] deg, c in [-180, 180] deg. Absolute times differ.",
        "- Zig-zag and the eq. (5.2) nearest neighbour ignore (zig-zag) or weigh (NN) the random",
        "  orientation changes between neighbours; how badly they do depends on the spread of",
        "  B, C and on alpha, beta, which the thesis does not give (here alpha = 1, beta = the",
        "  squared ratio of the mean linear to the mean rotary velocity limit).",
        "- 'bound' is holeseq's lower bound (the optimum is at or above it), not Concorde's",
        "  optimum: 'vs bnd' is an upper limit of the distance to the optimum.",
        "- 'best' (fast-tsp + polish) is the method holeseq writes; 'proposed' is the thesis'",
        "  chained 2-opt at the same time budget; 'vs best' is how much faster best's order is.",
    ]
    return "\n".join(out)
