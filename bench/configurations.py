"""Benchmark: what choosing every hole's rotary solution with the order saves (issue 22).

Parts whose holes point all round the pole, where a B/C table reaches each direction as
``(B, C)`` and ``(-B, C + 180)``: a dome (holes on a spherical cap, beams along the normals)
and a combustor ring (a cylinder's wall, beams inclined above the radial direction), their
holes in the order of a CAD export. Programmed as a CAM post does (each hole's solution the
one reached soonest from the previous hole's in that order, `cam_choice`), on the thesis'
machine and on the example head-head, A/C trunnion and head-table machines. For each: the
travel of `optimize` with ``--configurations program`` and ``choose``, the bound and gap of
each, the holes whose solution changed, the wall time; the written program is verified
(geometrically for ``choose``). The same parts programmed by tool vectors (``A3 B3 C3``, as
CAM posts for Sinumerik also write): ``program`` is then what the control chooses along the
order (each hole's solution nearest the previous one's), ``choose`` the solutions chosen and
written as axis positions (``--write-axes``). Prints JSON and a table.

Usage: python bench/configurations.py [--time-limit 10] [--parts dome ring]
       [--programs angles vectors] [--machines NAME ...] [--json-only]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from holeseq import Machine, nc
from holeseq.fixtures.sample import cam_choice
from holeseq.pipeline import optimize
from holeseq.pipeline.configurations import geometric_key

ROOT = Path(__file__).resolve().parents[1]


def _program(machine: Machine, holes, name: str) -> str:
    """A TRAORI program drilling ``holes`` ((tip (3,), direction (3,)) in order) with the
    solutions a CAM post writes, each hole fired for 0.2 s."""
    r1, r2 = machine.rotary_names
    out = [f"; {name}: {len(holes)} holes", "N10 G90 G71 G17", "N20 T1 D1", "N30 TRAORI",
           "N40 ORIWKS", f"N50 G0 X0 Y0 Z80 {r1}0 {r2}0"]  # fmt: skip
    n, prev = 60, (0.0, 0.0)
    for tip, d in holes:
        prev = cam_choice(machine, d, prev)
        rot = [(a + 180.0) % 360.0 - 180.0 if mod and a != 180.0 else a
               for a, mod in zip(prev, machine.modulo, strict=True)]  # fmt: skip
        x, y, z = tip
        out += [f"N{n} G0 X{x:.3f} Y{y:.3f} Z{z:.3f} {r1}{rot[0]:.3f} {r2}{rot[1]:.3f}",
                f"N{n + 10} M64", f"N{n + 20} G4 F0.2", f"N{n + 30} M65"]  # fmt: skip
        n += 40
    out += [f"N{n} G0 Z80", f"N{n + 10} TRAFOOF", f"N{n + 20} M30"]
    return "\n".join(out) + "\n"


def _vector_program(holes, name: str) -> str:
    """The same part programmed by tool vectors: the control chooses the rotary positions."""
    out = [f"; {name}: {len(holes)} holes, tool vectors", "N10 G90 G71 G17", "N20 T1 D1",
           "N30 TRAORI", "N40 ORIWKS", "N50 G0 X0 Y0 Z80 A3=0 B3=0 C3=1"]  # fmt: skip
    n = 60
    for (x, y, z), d in holes:
        out += [f"N{n} G0 X{x:.3f} Y{y:.3f} Z{z:.3f} A3={d[0]:.9f} B3={d[1]:.9f} C3={d[2]:.9f}",
                f"N{n + 10} M64", f"N{n + 20} G4 F0.2", f"N{n + 30} M65"]  # fmt: skip
        n += 40
    out += [f"N{n} G0 Z80", f"N{n + 10} TRAFOOF", f"N{n + 20} M30"]
    return "\n".join(out) + "\n"


# what is compared on each kind of program: its own solutions (for vectors the control's,
# along the order) against solutions chosen with the order (vectors written as axes)
PROGRAMS = {
    "angles": (_program, {"configurations": "choose"}),
    "vectors": (
        lambda m, holes, name: _vector_program(holes, name),
        {"configurations": "choose", "write_axes": True},
    ),
}


def dome(holes: int = 500, radius: float = 150.0, seed: int = 0) -> list:
    """Holes on a spherical cap (8..50 deg from the pole), beams along the normals, in the
    order of a CAD export (random): the CAM post's solutions follow that order."""
    rng = np.random.default_rng(seed)
    th = np.arccos(rng.uniform(np.cos(np.radians(50.0)), np.cos(np.radians(8.0)), holes))
    ph = rng.uniform(-np.pi, np.pi, holes)
    d = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)
    return [(radius * v - np.array([0.0, 0.0, radius]), v) for v in d]


def ring(holes: int = 500, radius: float = 120.0, incline: float = 35.0, seed: int = 1) -> list:
    """A cylinder's wall (axis z, 60 mm high) drilled with beams inclined ``incline`` [deg]
    above the outward radial direction, in the order of a CAD export (random)."""
    rng = np.random.default_rng(seed)
    ph = rng.uniform(-np.pi, np.pi, holes)
    z = rng.uniform(-30.0, 30.0, holes)
    t = np.radians(incline)
    out = []
    for p, h in zip(ph, z, strict=True):
        radial = np.array([np.cos(p), np.sin(p), 0.0])
        d = np.cos(t) * radial + np.array([0.0, 0.0, np.sin(t)])
        out.append((radius * radial + np.array([0.0, 0.0, h]), d))
    return out


PARTS = {"dome": dome, "ring": ring}
MACHINES = {
    "thesis (B/C table)": lambda: Machine.default(),
    "head-head": lambda: Machine.from_toml(ROOT / "examples" / "machine-head-head.toml"),
    "A/C trunnion": lambda: Machine.from_toml(ROOT / "examples" / "machine-ac-trunnion.toml"),
    "head-table": lambda: Machine.from_toml(ROOT / "examples" / "machine-head-table.toml"),
}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--time-limit", type=float, default=10.0)
    ap.add_argument("--parts", nargs="+", default=list(PARTS), choices=list(PARTS))
    ap.add_argument("--programs", nargs="+", default=list(PROGRAMS), choices=list(PROGRAMS))
    ap.add_argument("--machines", nargs="+", default=list(MACHINES), choices=list(MACHINES))
    ap.add_argument("--json-only", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    for kind, mname, part in (
        (k, mn, p) for k in args.programs for mn in args.machines for p in args.parts
    ):
        m = MACHINES[mname]()
        write, choose_options = PROGRAMS[kind]
        try:
            text = write(m, PARTS[part](), part.upper())
            job = nc.parse(text, f"{part}.mpf", rotary=m.rotary_names)
            row = {"programs": kind, "machine": mname, "part": part, "holes": len(job.holes)}
            for conf, options in (("program", {}), ("choose", choose_options)):
                t0 = time.perf_counter()
                res = optimize(job, m, time_limit=args.time_limit, quiet=True, **options)
                rotary = {**res.axes_written, **res.rotary}
                key = geometric_key(m) if rotary else None
                _, rep = nc.render(job, res.order, rotary=rotary or None, pose_key=key)
                s = res.summary()
                row[conf] = {"travel_s": s["optimized_travel_s"], "bound_s": s["lower_bound_s"],
                             "gap_pct": s["gap_pct"], "changed": s["configurations_changed"],
                             "alternatives": s["configuration_alternatives"],
                             "control_chosen": s["control_chosen_holes"],
                             "verified": rep.checks[5],
                             "wall_s": time.perf_counter() - t0}  # fmt: skip
                row["planner_s"] = s["original_travel_s"]
        except ValueError as exc:  # a direction this machine does not reach
            rows.append({"programs": kind, "machine": mname, "part": part, "skipped": str(exc)})
            continue
        p, c = row["program"]["travel_s"], row["choose"]["travel_s"]
        row["saving_pct"] = 100.0 * (p - c) / p
        rows.append(row)
    out = {"cores": os.cpu_count(), "threads": "numba default (all cores)",
           "time_limit_s": args.time_limit, "rows": rows}  # fmt: skip
    print(json.dumps(out, indent=2))
    if not args.json_only:
        print(f"\n--configurations program vs choose (vectors: the control's vs chosen and "
              f"written, --write-axes), {args.time_limit:g} s, {os.cpu_count()} cores")  # fmt: skip
        print(f"{'programs':>8} {'machine':>19} {'part':>5} {'holes':>5} {'planner':>8} "
              f"{'program':>8} {'gap %':>5} {'choose':>8} {'gap %':>5} {'saved %':>7} "
              f"{'changed':>7}")  # fmt: skip
        for r in rows:
            if "skipped" in r:
                print(
                    f"{r['programs']:>8} {r['machine']:>19} {r['part']:>5}  skipped: {r['skipped']}"
                )
                continue
            p, c = r["program"], r["choose"]
            print(f"{r['programs']:>8} {r['machine']:>19} {r['part']:>5} {r['holes']:>5} "
                  f"{r['planner_s']:>8.2f} "
                  f"{p['travel_s']:>8.2f} {p['gap_pct'] or 0:>5.2f} {c['travel_s']:>8.2f} "
                  f"{c['gap_pct'] or 0:>5.2f} {r['saving_pct']:>7.2f} "
                  f"{c['changed']:>7}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
