"""Each hole's rotary solution chosen with the order (issue 22, its measuring half): the
candidates of every hole (`Machine.rotary_for_direction`: both branches, every whole turn a
limited axis allows), and the cheapest choice along an order (`best_configurations` on the
candidates' exact move times).

A hole has alternatives only where a different solution is the same job by construction of
the program: programmed in workpiece coordinates under tool-centre-point control (TRAORI,
G43.4), by rotary axis words, every rotary axis written by its group (none left where a block
before the group put it), outside a swivel; a Sinumerik tool vector (``A3 B3 C3``) too when
its block is written with the rotary axes instead (``write_axes``: else the control chooses,
`holeseq.machine.control_chosen`); every hole of a hole list (workpiece poses: its rotary
columns are written). Every other hole keeps its programmed solution as its only candidate.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from holeseq.costs.matrix import pair_bounds, pair_times
from holeseq.machine import hole_poses
from holeseq.machine.model import Machine
from holeseq.nc import HoleList, Program
from holeseq.nc.program import VECTOR_AXES
from holeseq.nc.sinumerik import rotary_word
from holeseq.sequencing import OrderedClusters, lower_bound
from holeseq.sequencing.configurations import best_configurations
from holeseq.sequencing.core import Problem

__all__ = [
    "MAX_CANDIDATES",
    "RotaryCandidates",
    "choosable",
    "choose_along",
    "choose_bound",
    "geometric_key",
    "least_bounds",
    "rotary_candidates",
]

# solutions kept per hole, nearest the programmed one first: a B/C table has 2 (a limited C
# of two turns 4), a head-head fork with C limited to +-370 deg up to 4
MAX_CANDIDATES = 4
# pairs of holes whose candidates' bounds are computed at once by `choose_bound` (with 4
# candidates, 16 moves a pair: 2 x 16 x 8 bytes of indices a pair, 50 MB a chunk)
CHUNK_PAIRS = 200_000


@dataclass(frozen=True)
class RotaryCandidates:
    """Every hole's candidate poses ``[x, y, z, r1, r2]`` [mm, deg], shape (n, K, 5), the
    programmed one first; ``count`` (n,) how many each has (the rest repeat the first)."""

    poses: np.ndarray
    count: np.ndarray

    def choose(self, choice: np.ndarray) -> np.ndarray:
        """The poses (n, 5) of candidates ``choice`` (n,)."""
        return self.poses[np.arange(self.poses.shape[0]), np.asarray(choice, dtype=np.int64)]

    def nearest(self, reference, modulo) -> np.ndarray:
        """Every hole's candidate nearest the rotary position ``reference`` (r1, r2) [deg]
        (the sum of the two angle changes, the short way on a modulo axis), shape (n,): one
        reference for all, where the program's may alternate (on a modulo axis not one
        branch: past 90 deg of C the other branch is nearer; `branches`)."""
        return np.argmin(self._distance(reference, modulo), axis=1)

    def _distance(self, reference, modulo) -> np.ndarray:
        """Every candidate's rotary distance [deg] from ``reference`` (`nearest`), shape
        (n, K); inf for the repeats past ``count``."""
        d = np.zeros(self.poses.shape[:2])
        for j, mod in enumerate(modulo):
            x = self.poses[:, :, 3 + j] - reference[j]
            d += np.abs((x + 180.0) % 360.0 - 180.0) if mod else np.abs(x)
        d[np.arange(d.shape[1])[None, :] >= self.count[:, None]] = np.inf
        return d

    def branches(self, reference, modulo) -> list[np.ndarray]:
        """One branch for every hole, shape (n,) each: the candidates whose tilting axis
        (the one whose sign the other branch flips: B of a B/C table, A of an A/C trunnion)
        is >= 0, then <= 0, each the nearest ``reference`` (`nearest`) of those (the nearest
        of all where a hole has none of that sign); [] where no axis flips sign."""
        has = self.count > 1
        if not has.any():
            return []
        live = np.arange(self.poses.shape[1])[None, :] < self.count[:, None]
        flips = []  # holes whose candidates on axis j are +v and -v (not C and C - 360)
        for j in range(2):
            hi = np.where(live, self.poses[:, :, 3 + j], -np.inf)[has].max(axis=1)
            lo = np.where(live, self.poses[:, :, 3 + j], np.inf)[has].min(axis=1)
            flips.append(int(((hi > 1e-9) & (np.abs(hi + lo) < 1e-6)).sum()))
        j = int(np.argmax(flips))
        if flips[j] < has.sum() / 2:  # no sign-symmetric branches (a general chain)
            return []
        d = self._distance(reference, modulo)
        out = []
        for sign in (1.0, -1.0):
            wrong = sign * self.poses[:, :, 3 + j] < -1e-9
            ds = np.where(wrong, d + 1e6, d)  # the other sign only where none has this one
            out.append(np.argmin(ds, axis=1))
        return out

    @property
    def alternatives(self) -> int:
        """Holes with more than one candidate."""
        return int((self.count > 1).sum())


_PLAIN = re.compile(r"^[A-Z][+-]?(\d+\.?\d*|\.\d+)$")


def choosable(job: Program | HoleList, machine: Machine, write_axes: bool = False) -> np.ndarray:
    """Which holes may take another rotary solution (the module docstring), shape (n,);
    ``write_axes``: Sinumerik tool vectors too, written as rotary axis positions."""
    if isinstance(job, HoleList):  # workpiece poses: the columns take another solution
        return np.ones(job.n_holes, dtype=bool)
    rot = machine.rotary_names
    vectors = write_axes and job.dialect == "sinumerik"
    return np.array(
        [
            h.transformation == "TRAORI"
            and not h.swivel_rotary
            and (
                (vectors and h.orientation == "vector")
                or (
                    h.orientation == "angles"
                    and not (set(rot) & set(h.implicit))
                    # a plain position (not C=DC(...) or C=ACP(...), whose direction rules
                    # differ)
                    and all(_PLAIN.match(h.words.get(a, "")) for a in rot)
                )
            )
            for h in job.holes
        ],
        dtype=bool,
    )


def _as_written(value: float, modulo: bool) -> float:
    """A rotary position [deg] as the program will hold it: a modulo axis within (-180, 180]
    (the timing takes the short way, as the program's own), ten decimals (`rotary_word`)."""
    if modulo:
        value = 180.0 - (180.0 - value) % 360.0
    return float(rotary_word("", value))


def rotary_candidates(
    job: Program | HoleList, machine: Machine, poses: np.ndarray,
    max_candidates: int = MAX_CANDIDATES, holes: np.ndarray | None = None,
) -> RotaryCandidates:  # fmt: skip
    """The candidates of every hole of ``job`` at ``poses`` (n, 5) (`hole_poses`): every
    solution of the holes ``holes`` (n,) bool (default `choosable`), the others' own."""
    p = np.asarray(poses, dtype=float)
    n = p.shape[0]
    out = np.repeat(p[:, None, :], max_candidates, axis=1)
    count = np.ones(n, dtype=np.int64)
    ok = choosable(job, machine) if holes is None else np.asarray(holes, dtype=bool)
    dirs = machine.tool_direction(p)
    for i in np.flatnonzero(ok):
        try:
            sols = machine.rotary_for_direction(dirs[i], near=tuple(p[i, 3:]))
        except ValueError:  # its own solution only (the reach check names the others)
            continue
        k = 1
        for r1, r2 in sols:
            if k == max_candidates:
                break
            r = [_as_written(v, mod) for v, mod in zip((r1, r2), machine.modulo, strict=True)]
            if abs(r[0] - p[i, 3]) < 1e-9 and abs(r[1] - p[i, 4]) < 1e-9:
                continue  # the programmed one, already first
            if any(abs(r[0] - q[3]) < 1e-9 and abs(r[1] - q[4]) < 1e-9 for q in out[i, 1:k]):
                continue
            out[i, k, 3:] = r
            k += 1
        count[i] = k
    return RotaryCandidates(out, count)


def choose_along(
    machine: Machine, cand: RotaryCandidates, order: np.ndarray, start: np.ndarray | None,
    strategy: str, path: str,
) -> tuple[np.ndarray, float]:  # fmt: skip
    """The cheapest candidate of every hole (n,) for holes visited in ``order`` from the pose
    ``start`` (or from the first hole), and that walk's exact travel [s]: every candidates'
    move timed (`pair_times`, (n - 1) k^2 moves), then `best_configurations`."""
    o = np.asarray(order, dtype=np.int64)
    n, K = cand.poses.shape[:2]
    flat = cand.poses.reshape(n * K, 5)
    nodes = flat if start is None else np.vstack([flat, np.asarray(start, dtype=float)])
    a_idx, b_idx = np.meshgrid(np.arange(K), np.arange(K), indexing="ij")
    src = (o[:-1, None, None] * K + a_idx[None]).ravel()
    dst = (o[1:, None, None] * K + b_idx[None]).ravel()
    step = pair_times(machine, nodes, src, dst, strategy, path).reshape(len(o) - 1, K, K)
    if start is None:
        first = np.zeros(K)
    else:
        first = pair_times(machine, nodes, np.full(K, n * K), o[0] * K + np.arange(K),
                           strategy, path)  # fmt: skip
    res = best_configurations(first, step, cand.count[o])
    choice = np.zeros(n, dtype=np.int64)
    choice[o] = res.choice
    return choice, res.cost


def geometric_key(machine: Machine):
    """A `holeseq.nc.verify` pose key: a hole is its every non-rotary value, its tool tip and
    its beam direction in workpiece coordinates (rounded to 1e-9: a hole at another rotary
    solution of the same direction is the same hole; a B sign flipped without C + 180 deg is
    not)."""
    cache: dict = {}
    rot = set(machine.rotary_names)
    vector = set(VECTOR_AXES)  # a tool vector written as rotary axes is the same direction

    def key(prog, hole) -> tuple:
        if isinstance(prog, HoleList):  # a hole by its index: its row but the rotary columns
            _, tips, dirs = _geometry(prog)
            skip = set(prog.rotary_columns)
            row = tuple(v for c, v in enumerate(prog.texts[hole]) if c not in skip)
            return (row, int(prog.group_of[hole]), tuple(tips[hole]), tuple(dirs[hole]))
        _, tips, dirs = _geometry(prog)
        own = tuple((k, v) for k, v in sorted(hole.values.items()) if k not in rot | vector)
        return (*own, tuple(tips[hole.index]), tuple(dirs[hole.index]))

    def _geometry(prog) -> tuple:
        got = cache.get(id(prog))
        if got is None:
            P = hole_poses(prog, machine)
            got = cache[id(prog)] = (prog, np.round(P[:, :3], 9) + 0.0,
                                     np.round(machine.tool_direction(P), 9) + 0.0)  # fmt: skip
        return got

    return key


def least_bounds(
    machine: Machine, nodes: np.ndarray, x: np.ndarray, y: np.ndarray, ok: np.ndarray,
    path: str,
) -> np.ndarray:  # fmt: skip
    """The least `pair_bounds` [s] over each row's moves ``x[r, c] -> y[r, c]`` where
    ``ok[r, c]`` (all (m, c)), shape (m,): a move's bound is taken only where its joint-space
    time (s1, a part of that bound and ~10 times cheaper) is below the least so far (the
    head-head dome of 500 holes with 4 candidates each: 8.3 s -> 3.0 s)."""
    s1 = np.full(x.shape, np.inf)
    s1[ok] = pair_bounds(machine, nodes, x[ok], y[ok], "joint")
    best = np.full(x.shape[0], np.inf)
    if path == "joint":
        return s1.min(axis=1)
    rank = np.argsort(s1, axis=1)
    rows = np.arange(x.shape[0])
    for r in range(rank.shape[1]):
        c = rank[:, r]
        need = s1[rows, c] < best
        if not need.any():
            break
        sel, cs = rows[need], c[need]
        best[sel] = np.minimum(best[sel], pair_bounds(machine, nodes, x[sel, cs], y[sel, cs], path))
    return best


def choose_bound(
    machine: Machine, cand: RotaryCandidates, labels: np.ndarray, start: np.ndarray | None,
    order: np.ndarray, strategy: str, path: str, time_limit: float,
    first: int | None = None, last: int | None = None,
) -> float:  # fmt: skip
    """A lower bound [s] of the travel over every order keeping the groups ``labels`` (n,)
    one after another and every choice of candidates: the LP bound (`lower_bound`) on the
    matrix of, for each pair of holes, the cheapest move over their candidates (lower bounds
    of it, refined to exact times where the LP looks), from ``start`` (the approach pose) or
    the fixed ``first`` hole; ``order`` (n,) seeds it."""
    n, K = cand.poses.shape[:2]
    flat = cand.poses.reshape(n * K, 5)
    nodes = flat if start is None else np.vstack([flat, np.asarray(start, dtype=float)])
    N = n + (start is not None)
    lab = np.asarray(labels, dtype=np.int64)
    lab = lab if start is None else np.r_[lab, 0]
    ii, jj = np.triu_indices(N, 1)
    keep = np.abs(lab[ii] - lab[jj]) <= 1
    ii, jj = ii[keep], jj[keep]
    count = np.r_[cand.count, 1] if start is not None else cand.count

    def node(i, c):  # flat index of candidate c of node i (the start: its one pose)
        return np.where(i == n, n * K, i * K + c)

    def combos(a, b):  # every candidate pair of the pairs (a, b): (m, K^2) flat indices
        ca, cb = np.divmod(np.arange(K * K), K)
        ok = (ca[None] < count[a][:, None]) & (cb[None] < count[b][:, None])
        return node(a[:, None], ca[None]), node(b[:, None], cb[None]), ok

    # s2 need not keep the axes' limits and LinuxCNC does not: no bound but their own times
    timed = strategy in ("s2", "linuxcnc")

    def cheapest_bound(a, b):
        x, y, ok = combos(a, b)
        if timed:
            out = np.full(x.shape, np.inf)
            out[ok] = pair_times(machine, nodes, x[ok], y[ok], strategy, path)
            return out.min(axis=1)
        return least_bounds(machine, nodes, x, y, ok, path)

    def cheapest_time(a, b):
        """The cheapest exact move over the candidates: by increasing bound, timing only
        the candidates whose bound is below the best time so far."""
        x, y, ok = combos(a, b)
        lb = np.full(x.shape, np.inf)
        lb[ok] = (pair_times(machine, nodes, x[ok], y[ok], strategy, path) if timed
                  else pair_bounds(machine, nodes, x[ok], y[ok], path))  # fmt: skip
        rank = np.argsort(lb, axis=1)
        rows = np.arange(a.size)
        best = np.full(a.size, np.inf)
        for r in range(rank.shape[1]):
            c = rank[:, r]
            need = lb[rows, c] < best
            if not need.any():
                break
            sel = rows[need]
            t = pair_times(machine, nodes, x[sel, c[need]], y[sel, c[need]], strategy, path)
            best[sel] = np.minimum(best[sel], t)
        return best

    B = np.zeros((N, N))
    for c0 in range(0, ii.size, CHUNK_PAIRS):  # (pairs, K^2) index arrays: memory in step
        a, b = ii[c0 : c0 + CHUNK_PAIRS], jj[c0 : c0 + CHUNK_PAIRS]
        B[a, b] = B[b, a] = cheapest_bound(a, b)
    exact = np.full((N, N), timed)
    np.fill_diagonal(exact, True)
    oc = OrderedClusters.around(lab, B) if lab.max() > 0 else None

    class Refine:  # a CostRefiner: the cheapest exact move over the candidates
        def __init__(self) -> None:
            self.exact = exact

        def __call__(self, a, b):
            t = cheapest_time(a, b)
            exact[a, b] = exact[b, a] = True
            return t if oc is None else t + oc.extra(a, b)

    Bs = B if oc is None else oc.apply(B.copy())
    s = n if start is not None else first
    pb = Problem(C=Bs, start=s, end=last, forbidden=None if oc is None else oc.forbidden(),
                 clusters=oc)  # fmt: skip
    o = np.asarray(order, dtype=np.int64)
    seed = o if start is None else np.r_[n, o]
    return float(lower_bound(pb, seed, time_limit, refine=Refine()) - pb.offset)
