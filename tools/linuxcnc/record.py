#!/usr/bin/python3
"""Record hole-to-hole traces from a headless LinuxCNC 2.9 simulation (TCP mode).

Runs with Debian's python3 (the `linuxcnc` module lives there):

    /usr/bin/python3 tools/linuxcnc/record.py --out tests/data/linuxcnc --moves 40 --seed 1
    /usr/bin/python3 tools/linuxcnc/record.py --ini holeseq-xyzac.ini --modes G61 \
        --name kins-xyzac --out tests/data/linuxcnc --moves 30 --seed 2

For each blend mode (G61 exact stop, G64 blending) it writes a G-code program of rapid moves
(G0) between random poses, each followed by a dwell, runs it on the simulated machine of the
INI (here: ``holeseq-xyzbc.ini``, xyzbc-trt-kins; ``holeseq-xyzac.ini``, xyzac-trt-kins;
``holeseq-5axis.ini``, 5axiskins, a B/C head) while `halsampler` logs every servo cycle
(1 ms), and writes ``<name>-<mode>.csv.gz`` (t_s, the joints X Y Z and the two rotary ones,
the world coordinates x y z and the two rotary ones; the moves and 25 ms of rest either side
of each) and ``program-<mode>.ngc`` (name ``trace``). Needs linuxcnc-uspace; as root,
RTAPI_UID must name a normal user (the script sets it to 1000 if unset).
"""

from __future__ import annotations

import argparse
import gzip
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
KEEP_REST = 25  # samples [1 ms] of rest kept before and after every move


def coordinates(ini: Path) -> str:
    """The INI's [TRAJ] COORDINATES, e.g. XYZBC, XYZAC, XYZBCW."""
    sec = None
    for raw in ini.read_text().splitlines():
        line = raw.split("#")[0].strip()
        if line.startswith("["):
            sec = line.strip("[]")
        elif sec == "TRAJ" and line.replace(" ", "").startswith("COORDINATES="):
            return line.split("=", 1)[1].strip().replace(" ", "")
    return "XYZBC"


def program(mode: str, moves: int, seed: int, rotary: str = "BC") -> str:
    r1, r2 = rotary
    rng = random.Random(seed)
    lines = ["%", f"({mode} rapid moves with dwells, seed {seed})", "G21 G90 G17 G40 G49", mode]
    lines.append(f"G0 X0 Y0 Z0 {r1}0 {r2}0")
    lines.append("G4 P0.3")
    for _ in range(moves):
        scale = rng.choice([0.3, 3.0, 10.0, 40.0])
        x, y, z = (round(rng.uniform(-1, 1) * scale, 3) for _ in range(3))
        a = round(rng.uniform(-60, 60) if rng.random() < 0.7 else 0.0, 3)
        c = round(rng.uniform(-180, 180) if rng.random() < 0.7 else 0.0, 3)
        if r1 == "C":  # a C head first: C turns, the tilt second
            a, c = c, a
        lines.append(f"G0 X{x} Y{y} Z{z} {r1}{a} {r2}{c}")
        lines.append("G4 P0.3")
    lines += ["M2", "%"]
    return "\n".join(lines) + "\n"


def wait(stat, cond, timeout: float, what: str) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        stat.poll()
        if cond(stat):
            return
        time.sleep(0.05)
    raise TimeoutError(what)


def run(
    mode: str,
    moves: int,
    seed: int,
    out: Path,
    ini: str = "holeseq-xyzbc.ini",
    name: str = "trace",
    given: Path | None = None,
) -> None:
    work = Path(tempfile.mkdtemp(prefix="holeseq-lcnc-"))
    work.chmod(0o777)  # rtapi_app drops to RTAPI_UID and works in here
    for f in (ini, "holeseq.tbl"):
        shutil.copy(HERE / f, work / f)
    letters = coordinates(HERE / ini)[:5]
    ngc = given.read_text() if given is not None else program(mode, moves, seed, letters[3:5])
    (work / "prog.ngc").write_text(ngc)
    env = dict(os.environ)
    if os.geteuid() == 0:
        env.setdefault("RTAPI_UID", "1000")
        # rtapi_app (as that user) binds $HOME/.rtapi_fifo: HOME must be writable by it
    env.pop("DISPLAY", None)
    os.environ["HOME"] = env["HOME"] = str(work)  # the tool table's mmap is found there
    lc = subprocess.Popen(
        ["linuxcnc", str(work / ini)],
        cwd=work,
        env=env,
        stdin=subprocess.PIPE,
        stdout=open(work / "linuxcnc.log", "w"),
        stderr=subprocess.STDOUT,
    )
    sampler = None
    try:
        import linuxcnc  # Debian's python3 only; after HOME is set (it maps files there)

        # a stat made before the task and io programs are up never recovers: wait for them
        for _ in range(300):
            if (work / (Path(ini).stem + "_cmds.hal")).exists():
                break
            time.sleep(0.1)
        time.sleep(5.0)
        stat = linuxcnc.stat()
        stat.poll()
        cmd = linuxcnc.command()
        cmd.state(linuxcnc.STATE_ESTOP_RESET)
        cmd.state(linuxcnc.STATE_ON)
        wait(stat, lambda s: s.task_state == linuxcnc.STATE_ON, 10, "machine on")
        cmd.mode(linuxcnc.MODE_MANUAL)
        cmd.wait_complete()
        cmd.home(-1)
        wait(stat, lambda s: all(s.homed[:5]), 20, "homing")
        raw = open(work / "raw.txt", "w")
        sampler = subprocess.Popen(["halsampler", "-t"], stdout=raw, env=env)
        time.sleep(0.5)
        cmd.mode(linuxcnc.MODE_AUTO)
        cmd.wait_complete()
        cmd.program_open(str(work / "prog.ngc"))
        cmd.auto(linuxcnc.AUTO_RUN, 0)
        time.sleep(0.5)
        wait(stat, lambda s: s.interp_state == linuxcnc.INTERP_IDLE, 600, "program end")
        time.sleep(0.5)
    finally:
        if sampler is not None:
            sampler.terminate()
            sampler.wait()
        try:
            lc.communicate(b"\n", timeout=30)
        except subprocess.TimeoutExpired:
            lc.kill()
    rows = []
    for line in (work / "raw.txt").read_text().splitlines():
        parts = line.split()
        if len(parts) == 11:
            rows.append(parts)
    if not rows:
        sys.exit(f"no samples recorded; see {work / 'linuxcnc.log'}")
    n0 = int(rows[0][0])
    # keep the moves and KEEP_REST samples of rest on either side (the file stays small)
    joints = [tuple(r[1:6]) for r in rows]
    moving = [i for i in range(1, len(rows)) if joints[i] != joints[i - 1]]
    keep = set()
    for i in moving:
        keep.update(range(max(0, i - 1 - KEEP_REST), min(len(rows), i + KEEP_REST + 1)))
    out.mkdir(parents=True, exist_ok=True)
    if given is not None:
        # a whole program: every sample where the joints start or stop moving (the last at
        # rest, the first moving, the last moving, the first at rest), with the first and
        # last samples: the program's moves and its rests between them, compactly
        edges = {0, len(rows) - 1}
        for i in range(1, len(rows) - 1):
            if (joints[i] != joints[i - 1]) != (joints[i + 1] != joints[i]):
                edges.update((i - 1, i, i + 1))
        with gzip.open(out / f"{name}.csv.gz", "wt") as f:
            f.write("t_s," + ",".join(letters) + "\n")
            for i in sorted(edges):
                r = rows[i]
                f.write(f"{(int(r[0]) - n0) * 0.001:.3f}," + ",".join(r[1:6]) + "\n")
        print(f"{given.name}: {len(edges)} of {len(rows)} samples -> {out / f'{name}.csv.gz'}")
        shutil.rmtree(work, ignore_errors=True)
        return
    with gzip.open(out / f"{name}-{mode}.csv.gz", "wt") as f:
        f.write("t_s," + ",".join(letters) + "," + ",".join(letters.lower()) + "\n")
        for i in sorted(keep):
            r = rows[i]
            f.write(f"{(int(r[0]) - n0) * 0.001:.3f}," + ",".join(r[1:]) + "\n")
    (out / f"{'program' if name == 'trace' else name}-{mode}.ngc").write_text(ngc)
    print(f"{mode}: {len(keep)} of {len(rows)} samples -> {out / f'{name}-{mode}.csv.gz'}")
    shutil.rmtree(work, ignore_errors=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("tests/data/linuxcnc"))
    ap.add_argument("--moves", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--modes", default="G61,G64")
    ap.add_argument("--ini", default="holeseq-xyzbc.ini", help="an INI beside this script")
    ap.add_argument("--name", default="trace", help="the files' name: <name>-<mode>.csv.gz")
    ap.add_argument(
        "--program", type=Path, help="run this program instead (one file: <name>.csv.gz)"
    )
    args = ap.parse_args()
    if args.program is not None:
        run("", 0, 0, args.out, args.ini, args.name, args.program.resolve())
        return
    for mode in args.modes.split(","):
        run(mode, args.moves, args.seed, args.out, args.ini, args.name)


if __name__ == "__main__":
    main()
