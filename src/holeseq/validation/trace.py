"""Measured axis traces: reading them, and splitting them into rest-to-rest moves.

A trace is time plus the machine axes X Y Z B C at the controller's sampling: a CSV file with
a header (columns found by name: ``t``/``time``/``t_s`` and ``X Y Z B C``, any case), or
LinuxCNC's ``halsampler`` output (whitespace-separated, no header; with ``-t`` the first
column is the sample number) with ``columns`` saying which column is which. ``units`` scale
what was logged to [s], [mm] and [deg].

`split_moves` finds the rests (runs of samples that stay within the noise of one position)
and times every move between two rests from midway between the last sample still at the
start (within ``k`` noise of it) and the next, to midway between the last sample not yet at
the goal and the first that is: unbiased whatever the phase of the sampling. With noise, a
move is seen late and lost early by the time its displacement takes to exceed the
threshold; `holeseq.validation.comparison` times its models the same way.
"""

from __future__ import annotations

import gzip
import itertools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from holeseq.errors import InputError
from holeseq.files import read_input
from holeseq.motion.trajectory import move_plan

__all__ = ["Move", "Trace", "position_noise", "read_trace", "simulate_trace", "split_moves"]

AXES = ("X", "Y", "Z", "B", "C")
TIME_NAMES = ("t", "t_s", "time", "time_s", "timestamp")
UNITS = {
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "length": {"mm": 1.0, "m": 1e3, "um": 1e-3, "in": 25.4},
    "angle": {"deg": 1.0, "rad": 180.0 / np.pi},
}


@dataclass
class Trace:
    """``t (N,)`` [s], ``q (N, 5)`` machine axes X Y Z B C [mm, deg]; ``period`` [s] the
    median sampling interval."""

    t: np.ndarray
    q: np.ndarray
    source: str = ""

    @property
    def period(self) -> float:
        return float(np.median(np.diff(self.t))) if self.t.size > 1 else 0.0


@dataclass
class Move:
    """One rest-to-rest move of a trace: samples ``i0`` (last at the start) to ``i1`` (first
    at the goal), crossing times ``t0, t1`` [s], ``duration`` [s], rest positions ``q0, q1``
    (5,), and the measured peak velocity and acceleration per axis (5,) [mm/s, deg/s...]."""

    index: int
    i0: int
    i1: int
    t0: float
    t1: float
    q0: np.ndarray
    q1: np.ndarray
    peak_velocity: np.ndarray = field(repr=False)
    peak_acceleration: np.ndarray = field(repr=False)
    tol: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(5))

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    @property
    def samples(self) -> slice:
        """The move's samples and two either side (what its peaks are measured on)."""
        return motion_samples(self.i0, self.i1)


def motion_samples(i0: int, i1: int) -> slice:
    return slice(max(i0 - 2, 0), i1 + 3)


def _open_text(path: Path) -> str:
    raw = read_input(path, "trace file")
    if raw[:2] == b"\x1f\x8b":
        raw = gzip.decompress(raw)
    return raw.decode("utf-8", errors="replace")


def _parse_units(units: str | None, path: Path) -> tuple[float, float, float]:
    scale = {"time": 1.0, "length": 1.0, "angle": 1.0}
    if not units:
        return scale["time"], scale["length"], scale["angle"]
    for part in units.split(","):
        u = part.strip()
        for kind, table in UNITS.items():
            if u in table:
                scale[kind] = table[u]
                break
        else:
            known = ", ".join(k for t in UNITS.values() for k in t)
            raise InputError(f"--units: unknown unit {u!r} (known: {known})", path=path)
    return scale["time"], scale["length"], scale["angle"]


def read_trace(
    path: str | Path,
    columns: str | None = None,
    units: str | None = None,
    axes: tuple[str, ...] = AXES,
) -> Trace:
    """Read a measured trace (see the module docstring).

    Parameters
    ----------
    columns : str, optional
        Comma-separated names or 0-based indices of the columns ``t`` and ``axes`` (in that
        order); needed for files without a header. For ``halsampler -t`` output without a
        time column, ``n`` as the time column is the sample number, scaled by ``units``'
        time unit (e.g. ``ms`` for a 1 ms servo thread).
    units : str, optional
        Comma-separated units of time (s, ms, us), length (mm, m, um, in), angle (deg, rad).
    axes : tuple of 5 str
        The machine's axes in its order (`Machine.axis_names`): the trace's ``q`` columns.
    """
    path = Path(path)
    text = _open_text(path)
    ts, ls, as_ = _parse_units(units, path)
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError("trace file is empty", path=path)
    sep = "," if "," in lines[0] else None
    first = [c.strip() for c in (lines[0].split(sep) if sep else lines[0].split())]

    def is_num(s: str) -> bool:
        try:
            float(s)
            return True
        except ValueError:
            return False

    header = not all(is_num(c) for c in first)
    names = first if header else [str(i) for i in range(len(first))]
    want = [c.strip() for c in columns.split(",")] if columns else None
    if want is not None and len(want) != 6:
        raise InputError(
            f"--columns {columns!r}: give six columns (t, {', '.join(axes)})", path=path
        )
    idx = []
    for k, role in enumerate(("t", *axes)):
        if want is not None:
            w = want[k]
            if w.isdigit() and int(w) < len(names):
                idx.append(int(w))
                continue
            if w in names:
                idx.append(names.index(w))
                continue
            raise InputError(f"--columns: no column {w!r} (columns: {', '.join(names)})", path=path)
        cands = TIME_NAMES if role == "t" else (role, role.lower())
        found = [i for i, n in enumerate(names) if n in cands or n.lower() in cands]
        if not found:
            what = "a time column (t, time, t_s)" if role == "t" else f"a column {role}"
            raise InputError(
                f"no {what} in the header {', '.join(names)}; say which with --columns", path=path
            )
        idx.append(found[0])
    body = lines[1:] if header else lines
    start = 2 if header else 1
    data = np.empty((len(body), 6))
    for r, ln in enumerate(body):
        cells = ln.split(sep) if sep else ln.split()
        for k, i in enumerate(idx):
            try:
                data[r, k] = float(cells[i])
            except (IndexError, ValueError):
                cell = cells[i].strip() if i < len(cells) else "(missing)"
                role = ("t", *axes)[k]
                raise InputError(
                    f"{role} = {cell!r} is not a number", path=path, line=start + r
                ) from None
            if not np.isfinite(data[r, k]):
                raise InputError(f"{('t', *axes)[k]} is not finite", path=path, line=start + r)
    t = data[:, 0] * ts
    if t.size < 3:
        raise InputError(f"trace has {t.size} samples; a move needs more", path=path)
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise InputError(
            f"time does not increase ({t[bad[0] + 1]:g} s after {t[bad[0]]:g} s)",
            path=path,
            line=start + int(bad[0]) + 1,
        )
    q = data[:, 1:]
    q[:, :3] *= ls
    q[:, 3:] *= as_
    return Trace(t - t[0], q, str(path))


def position_noise(q: np.ndarray) -> np.ndarray:
    """Per-axis position noise (5,) [mm, deg] from the fourth differences: they vanish on
    the piecewise-cubic (s-curve) and piecewise-quadratic (trapezoid) motion of a controller
    but at its few switching instants, and are ``sqrt(70) sigma`` for white noise; the
    median ignores the switches."""
    if q.shape[0] < 8:
        return np.zeros(5)
    d4 = np.diff(q, 4, axis=0)
    return np.median(np.abs(d4), axis=0) / (0.6745 * np.sqrt(70.0))


def simulate_trace(
    machine,
    poses: np.ndarray,
    strategy: str = "s3",
    path: str = "tcp-great-circle",
    *,
    period: float = 0.002,
    dwell: float = 0.1,
    noise: float = 0.0,
    seed: int = 0,
    **options,
) -> Trace:
    """A trace the way a controller would log it: the moves ``poses[k] -> poses[k + 1]``
    (workpiece, (n, 5)) by ``strategy`` on ``path``, each followed by ``dwell`` [s] at rest,
    sampled every ``period`` [s] from a random phase, with Gaussian ``noise`` [mm, deg]."""

    rng = np.random.default_rng(seed)
    t_all, q_all = [], []
    clock = dwell
    q_rest = machine.to_machine(poses[0])
    phase = rng.uniform(0, period)
    segs = [(0.0, dwell, None, q_rest)]
    for k in range(len(poses) - 1):
        pl = move_plan(machine, poses[k], poses[k + 1], strategy, path, **options)
        segs.append((clock, clock + pl.duration, pl, None))
        clock += pl.duration
        q_end = pl.sample(np.array([pl.duration]))[1][0]
        segs.append((clock, clock + dwell, None, q_end))
        clock += dwell
    t = phase + period * np.arange(int((clock - phase) / period) + 1)
    q = np.empty((t.size, 5))
    for a, b, pl, q_fix in segs:
        sel = (t >= a) & (t < b) if b > a else np.zeros(t.size, bool)
        if not sel.any():
            continue
        if pl is None:
            q[sel] = q_fix
        else:
            q[sel] = pl.sample(t[sel] - a)[1]
    q[t >= segs[-1][1]] = segs[-1][3]
    t_all, q_all = t, q + noise * rng.standard_normal(q.shape)
    return Trace(t_all, q_all, f"simulated {strategy} on {path}")


def split_moves(
    trace: Trace, *, noise: np.ndarray | None = None, min_rest: float = 0.02, k: float = 5.0
) -> list[Move]:
    """Rest-to-rest moves of ``trace``.

    ``noise`` (5,) [mm, deg] is the position noise (estimated when not given); a sample is
    still when no axis steps by more than ``k`` noise (and 1e-9) from the one before; rests
    are still runs of at least ``min_rest`` [s]. Returns the moves in the order of the trace.
    """
    t, q = trace.t, trace.q
    sig = position_noise(q) if noise is None else np.asarray(noise, dtype=float)
    scale = np.maximum(np.ptp(q, axis=0), 1.0)
    tol = np.maximum(k * sig, 1e-12 * scale)
    step = np.abs(np.diff(q, axis=0))
    still = np.r_[True, np.all(step <= tol * np.sqrt(2.0), axis=1)]
    h = trace.period
    need = max(2, round(min_rest / h)) if h > 0 else 2
    # rests: runs of still samples
    edges = np.flatnonzero(np.diff(np.r_[0, still.astype(int), 0]))
    runs = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        mid = q[a + (b - a) // 4 : b - (b - a) // 4]
        # a rest stays put: its middle half within twice the threshold of its median (a slow
        # stretch of a move can have steps within the noise, not a constant position)
        if b - a >= need and np.all(np.abs(mid - np.median(mid, axis=0)) <= 2.0 * tol):
            runs.append((a, b))
    moves: list[Move] = []
    for (a0, b0), (a1, b1) in itertools.pairwise(runs):
        # rest positions: medians of the rests' middle halves (the ends of a still run may
        # be the slow start or arrival of a move, its steps within the noise)
        q0 = np.median(q[a0 + (b0 - a0) // 4 : b0 - (b0 - a0) // 4], axis=0)
        q1 = np.median(q[a1 + (b1 - a1) // 4 : b1 - (b1 - a1) // 4], axis=0)
        if np.all(np.abs(q1 - q0) <= tol):
            continue  # noise, not a move
        # from the middle of one rest to the middle of the next
        beg, end = a0 + (b0 - a0) // 2, a1 + (b1 - a1) // 2 + 1
        win = q[beg:end]
        dist0 = np.max(np.abs(win - q0) / tol, axis=1)
        dist1 = np.max(np.abs(win - q1) / tol, axis=1)
        i0 = beg + int(np.flatnonzero(dist0 > 1.0)[0]) - 1
        i1 = min(beg + int(np.flatnonzero(dist1 > 1.0)[-1]) + 1, end - 1)
        # the move left between samples i0 and i0 + 1 and arrived between i1 - 1 and i1:
        # the midpoints are unbiased whatever the phase of the sampling
        t0 = float(t[i0] + 0.5 * (t[i0 + 1] - t[i0]))
        t1 = float(t[i1] - 0.5 * (t[i1] - t[i1 - 1]))
        seg = motion_samples(i0, i1)
        v, acc = peaks(t[seg], q[seg])
        moves.append(Move(len(moves), i0, i1, t0, t1, q0, q1, v, acc, tol))
    return moves


def peaks(t, q) -> tuple[np.ndarray, np.ndarray]:
    """Peak |velocity| and |acceleration| per axis by central differences (5,), (5,)."""
    if t.size < 3:
        return np.zeros(5), np.zeros(5)
    v = np.gradient(q, t, axis=0)
    a = np.gradient(v, t, axis=0)
    return np.abs(v).max(axis=0), np.abs(a).max(axis=0)
