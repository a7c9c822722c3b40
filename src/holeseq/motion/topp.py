"""Strategy s4: time-optimal path parameterisation as linear programs (thesis section 4.4.2).

The timing law is ``w(s) = s_dot^2`` on a parameter ``s`` in [0, 1] of the path, a clamped
B-spline of degree 4 whose control points ``alpha`` are the LP's variables. With ``Q1, Q2,
Q3`` the path's derivatives in ``s``, every axis' limits are kept at grid points ``s_j``:

* velocity ``Q1^2 w <= v_max^2`` (eq. 4.32; one row: the tightest axis);
* acceleration ``|Q1 w'/2 + Q2 w| <= a_max`` (one ranged row per moving axis);
* jerk ``|Q1 w''/2 + 3/2 Q2 w' + Q3 w| sqrt(w*) + j_max w / (2 w*) <= 3/2 j_max``
  (eq. 4.38, two rows per axis), an inner approximation of ``|...| sqrt(w) <= j_max``
  around a reference ``w*`` (``sqrt(w*/w) >= 3/2 - w/(2 w*)``): a solution keeps the true
  jerk limit at the grid points whatever ``w*`` is, and ``w*`` itself is a solution if it
  kept the limits.

``formulation="thesis"`` is the thesis' own: ``s = u``, ``w = 0`` at both ends, one LP
without jerk and one with the jerk linearised around it (eq. 4.39, 4.40), objective ``max
integral w`` (eq. 4.31), time from eq. (4.43). Near a rest end ``w ~ c u``, so the
acceleration steps from 0 to ``q' c / 2`` at once (an unbounded jerk no grid point sees;
``info["start_acceleration"]``), and eq. (4.43) takes the ``u^(-1/2)`` end of the time
integral as a rectangle (``info["time_exact_s"]`` has the integral itself).

``formulation="holeseq"`` (the default) changes four things, each measured in
``bench/topp.py``:

1. *Rest ends by reparameterisation*: the path is taken as ``u = g(s)`` with ``g' = g'' =
   0`` at both ends, so a jerk-limited start ``u ~ t^3`` is ``s ~ t``: ``w(0) > 0`` is free,
   velocity and acceleration start at zero by construction, the jerk at an end is a grid
   row like any other, and ``integral ds / sqrt(w)`` has no singularity (Gauss-Legendre
   on every knot span, exact to rounding). ``g`` is ``6s^5 - 15s^4 + 10s^3``
   (``"smoothstep"``) or the s3 law of the same move (``"s3"``); ``"auto"`` (default) takes
   the s3 law where it already meets the joint-space bound s1, else the smooth step, and
   the s3 law again if that came out slower than s3. It also places the knots: uniform in
   ``s`` they crowd the ends in ``u`` (with 32 control points the first 4 of 28 spans cover
   the first 2.3 % of ``u``), where a short move spends its time.
2. *Started from s3*: with ``g`` the s3 law, ``w = 1/T3^2`` is that law itself, feasible
   at every instant, and the first point of the sequence below; a 7-segment s-curve's
   jerk steps, which no smooth spline of w can follow, are in ``g`` already.
3. *Sequential LP on the true objective*: each round linearises the jerk rows around the
   incumbent ``w*`` and maximises ``-dT/dw`` at ``w*`` (``objective="time"``; the thesis'
   ``integral w`` is ``"area"``), then searches the segment from ``w*`` to the LP's
   solution for the least time (every point of it keeps the linearised limits), until a
   round saves less than ``slp_tol``. The time never increases from round to round.
4. *Verified between grid points*: the law is sampled ``verify_factor`` times finer than
   the LP grid; where a limit slipped by more than ``SLIP_TOL`` those samples join the
   grid and the LP is solved again; what excess remains is removed by stretching time
   (``w / lam^2`` divides velocity, acceleration and jerk by ``lam, lam^2, lam^3``). The
   returned duration keeps every limit at every sample, and is never above s3's.

LPs are solved by HiGHS (dual simplex, the previous basis reused while the rows keep
their shape) on sparse matrices built directly, no modelling layer.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from functools import lru_cache

import highspy
import numpy as np

from holeseq.highs import silent_highs
from holeseq.machine import Machine
from holeseq.motion import kernels
from holeseq.motion.paths import Path
from holeseq.motion.plan import Plan, canonical, chain, profile_many
from holeseq.motion.spec import Knobs

DEGREE = 4
CONTROL_POINTS = 32
GRID_PER_SPAN = 4
VERIFY_FACTOR = 8
SLP_TOL = 1e-4
SLP_MAX = 8
REFINE_MAX = 3
SLIP_TOL = 5e-3
# s3 within this of the joint-space bound s1 is taken as optimal (nothing can gain more)
S1_TOL = 1e-3
FORMULATIONS = ("holeseq", "thesis")
REPARAMS = ("auto", "s3", "smoothstep", "none")
OBJECTIVES = ("time", "area")

# s4 starts from the s3 plan, with the default knobs
_K = Knobs()
_S3_KNOBS = (_K.grid_points, _K.fp_iters, _K.step0, _K.shape_tol, _K.g_min, _K.verify_samples)


def _bspline(knots, coefficients, degree, **options):
    """scipy's BSpline, imported on first use: scipy.interpolate is 0.4 s of every start of
    the command, and only s4 needs it."""
    from scipy.interpolate import BSpline

    return BSpline(knots, coefficients, degree, **options)


def _sparse():
    from scipy import sparse

    return sparse


class ToppError(RuntimeError):
    """HiGHS reported something other than an optimum (never expected: w = 0 is feasible)."""


@dataclass
class ToppResult:
    """An s4 timing law: ``w(s)`` as B-spline control points ``alpha`` on ``knots``, on the
    path ``u = reparam(s)``. ``duration`` [s]; ``info`` says what the solve did."""

    knots: np.ndarray
    alpha: np.ndarray
    reparam: _Reparam
    duration: float
    info: dict = field(default_factory=dict)

    def w(self, s, nu: int = 0) -> np.ndarray:
        """``w`` or its ``nu``-th derivative in ``s`` at ``s`` (array)."""
        spl = _bspline(self.knots, self.alpha, DEGREE, extrapolate=False)
        return spl(np.clip(s, 0.0, 1.0), nu)


class _Reparam:
    """``u = g(s)`` and ``g', g'', g'''`` at ``s`` (arrays)."""

    rest_ends = True

    def __call__(self, s):
        raise NotImplementedError


class _Identity(_Reparam):
    rest_ends = False

    def __call__(self, s):
        s = np.asarray(s, dtype=float)
        z = np.zeros_like(s)
        return s, np.ones_like(s), z, z


class _SmoothStep(_Reparam):
    def __call__(self, s):
        s = np.asarray(s, dtype=float)
        s2 = s * s
        return (
            s2 * s * (10.0 + s * (-15.0 + 6.0 * s)),
            30.0 * s2 * (1.0 - s) ** 2,
            60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
            60.0 * (1.0 - 6.0 * s + 6.0 * s2),
        )


class _S3Law(_Reparam):
    """The s3 law of the move, ``u(t)`` with ``t = T3 s``."""

    def __init__(self, f: float, g: float, T3: float):
        self.f, self.g, self.T3 = f, g, T3

    def __call__(self, s):

        T = self.T3
        pr = profile_many(self.f, self.g, T, np.asarray(s, dtype=float) * T)
        return pr[0], pr[1] * T, pr[2] * T**2, pr[3] * T**3


def _path_in_s(path: Path, s: np.ndarray, rp: _Reparam):
    """``dq/ds, d2q/ds2, d3q/ds3`` at ``s``, each (M, 5)."""
    g, g1, g2, g3 = rp(s)
    _, d1, d2, d3 = path.evaluate(g)
    g1, g2, g3 = g1[:, None], g2[:, None], g3[:, None]
    return d1 * g1, d2 * g1**2 + d1 * g2, d3 * g1**3 + 3.0 * d2 * g1 * g2 + d1 * g3


@lru_cache(maxsize=16)
def _knots(n_ctrl: int) -> np.ndarray:
    k = np.concatenate(
        [np.zeros(DEGREE), np.linspace(0.0, 1.0, n_ctrl - DEGREE + 1), np.ones(DEGREE)]
    )
    k.setflags(write=False)
    return k


@lru_cache(maxsize=16)
def _basis(n_ctrl: int, n_samples: int):
    """Samples ``s`` and the basis ``N, N', N''`` there, each (n_samples, n_ctrl)."""
    knots = _knots(n_ctrl)
    s = np.linspace(0.0, 1.0, n_samples)
    spl = _bspline(knots, np.eye(n_ctrl), DEGREE)
    out = (s, spl(s), spl(s, 1), spl(s, 2))
    for a in out:
        a.setflags(write=False)
    return out


@lru_cache(maxsize=16)
def _gauss_basis(n_ctrl: int, nodes: int = 8):
    """Gauss-Legendre nodes on every knot span: basis there (G, n_ctrl) and weights (G,)."""
    knots = _knots(n_ctrl)
    x, wt = np.polynomial.legendre.leggauss(nodes)
    br = np.unique(knots)
    a, b = br[:-1, None], br[1:, None]
    s = (0.5 * (b - a) * x + 0.5 * (b + a)).ravel()
    out = (_bspline(knots, np.eye(n_ctrl), DEGREE)(s), (0.5 * (b - a) * wt).ravel())
    for a in out:
        a.setflags(write=False)
    return out


def _gauss_time(alpha: np.ndarray) -> float:
    """``integral_0^1 ds / sqrt(w)`` (w > 0 on [0, 1])."""
    Ng, wt = _gauss_basis(alpha.size)
    w = Ng @ alpha
    return float(np.sum(wt / np.sqrt(w))) if np.all(w > 0) else float("inf")


def _time_gradient(alpha: np.ndarray) -> np.ndarray:
    """``-dT/dalpha`` (positive): where a faster law saves the most time."""
    Ng, wt = _gauss_basis(alpha.size)
    return 0.5 * (wt * np.maximum(Ng @ alpha, 1e-300) ** -1.5) @ Ng


def _line_search(a0: np.ndarray, a1: np.ndarray, iters: int = 40) -> np.ndarray:
    """The least-time point of the segment ``a0 -> a1`` (T is convex along it)."""
    Ng, wt = _gauss_basis(a0.size)
    w0, d = Ng @ a0, Ng @ (a1 - a0)

    def T(lam):
        w = w0 + lam * d
        return float(np.sum(wt / np.sqrt(w))) if np.all(w > 0) else np.inf

    lo, hi, r = 0.0, 1.0, 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = hi - r * (hi - lo), lo + r * (hi - lo)
    f1, f2 = T(x1), T(x2)
    for _ in range(iters):
        if f1 < f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - r * (hi - lo)
            f1 = T(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + r * (hi - lo)
            f2 = T(x2)
    lam = 0.5 * (lo + hi)
    if T(1.0) <= T(lam):
        lam = 1.0
    return a0 + lam * (a1 - a0)


def _thesis_time(s: np.ndarray, w: np.ndarray) -> float:
    """Eq. (4.43) on the grid ``s``: trapezoids inside, a rectangle on each end interval."""
    inv = 1.0 / np.sqrt(np.maximum(w[1:-1], 1e-300))
    h = np.diff(s)
    return float(h[0] * inv[0] + np.sum(0.5 * h[1:-1] * (inv[1:] + inv[:-1])) + h[-1] * inv[-1])


def _singular_time(knots: np.ndarray, alpha: np.ndarray) -> float:
    """``integral ds / sqrt(w)`` with ``w = 0`` at both ends: Gauss inside, and on the end
    spans ``s = h r^2`` to take out the ``s^(-1/2)`` singularity."""
    br = np.unique(knots)
    x, wt = np.polynomial.legendre.leggauss(16)
    spl = _bspline(knots, alpha, DEGREE)
    a, b = br[1:-2, None], br[2:-1, None]
    total = 0.0
    if a.size:
        w = spl((0.5 * (b - a) * x + 0.5 * (b + a)).ravel())
        if np.any(w <= 0):
            return float("inf")
        total += float(np.sum((0.5 * (b - a) * wt).ravel() / np.sqrt(w)))
    r = 0.5 * (x + 1.0)
    for lo, hi, flip in ((br[0], br[1], False), (br[-2], br[-1], True)):
        h = hi - lo
        w = spl(hi - h * r * r if flip else lo + h * r * r)
        if np.any(w <= 0):
            return float("inf")
        total += float(np.sum(wt * h * r / np.sqrt(w)))
    return total


def _kinematics(Q1, Q2, Q3, w0, w1, w2):
    """Axis velocity, acceleration, jerk (M, 5) of the law ``w`` on the path (eq. 4.13)."""
    sd = np.sqrt(np.maximum(w0, 0.0))[:, None]
    w1, w2, w0c = w1[:, None], w2[:, None], w0[:, None]
    v = Q1 * sd
    a = 0.5 * Q1 * w1 + Q2 * w0c
    j = (0.5 * Q1 * w2 + 1.5 * Q2 * w1 + Q3 * w0c) * sd
    return v, a, j


def _ratios(F, Fb, alpha, lim) -> tuple[float, np.ndarray]:
    """Time stretch that brings the samples within every limit, and per sample the largest
    of ``r_v, r_a^(1/2), r_j^(1/3)`` (ratios of peak to limit)."""
    w0, w1, w2 = (b @ alpha for b in Fb)
    v, a, j = _kinematics(*F, w0, w1, w2)
    r = np.maximum(
        np.max(np.abs(v) / lim[0], axis=1),
        np.maximum(
            np.sqrt(np.max(np.abs(a) / lim[1], axis=1)),
            np.cbrt(np.max(np.abs(j) / lim[2], axis=1)),
        ),
    )
    return float(np.max(r)), r


_LOCAL = threading.local()


def _highs() -> highspy.Highs:
    """This thread's HiGHS instance, made silent."""
    h = getattr(_LOCAL, "highs", None)
    if h is None:
        h = silent_highs()
        _LOCAL.highs = h
    return h


class _LP:
    """The LP of one move on one grid; rows rebuilt only for the jerk linearisation."""

    def __init__(self, Q1, Q2, Q3, N0, N1, N2, weights, lim, w_ref, upper):
        self.N0, self.N1, self.N2 = N0, N1, N2
        self.lim = lim
        self.w_ref = w_ref
        self.n = N0.shape[1]
        self.moving = np.max(np.abs(Q1), axis=0) > 0
        ax = np.flatnonzero(self.moving)
        self.ax = ax
        # velocity: one row per grid point, the tightest axis
        with np.errstate(divide="ignore"):
            vb = np.min(np.where(Q1[:, ax] != 0, lim[0, ax] ** 2 / Q1[:, ax] ** 2, np.inf), axis=1)
        keep = np.isfinite(vb)
        self.n_velocity = int(keep.sum())
        rows = [N0[keep] * w_ref / vb[keep, None]]
        lo = [np.full(keep.sum(), -np.inf)]
        hi = [np.ones(keep.sum())]
        # acceleration: ranged rows, per moving axis, scaled by the limit
        for i in ax:
            A = (0.5 * Q1[:, i, None] * N1 + Q2[:, i, None] * N0) * (w_ref / lim[1, i])
            rows.append(A)
            lo.append(-np.ones(A.shape[0]))
            hi.append(np.ones(A.shape[0]))
        self.static = np.vstack(rows)
        self.static_lo = np.concatenate(lo)
        self.static_hi = np.concatenate(hi)
        self.J = [
            0.5 * Q1[:, i, None] * N2 + 1.5 * Q2[:, i, None] * N1 + Q3[:, i, None] * N0 for i in ax
        ]
        self.cost = -weights
        self.upper = upper / w_ref
        self.h = _highs()
        self.solves = 0  # LPs
        self.runs = 0  # HiGHS runs (rows added between them)

    def solve(
        self,
        w_star: np.ndarray | None,
        cost: np.ndarray | None = None,
        x_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Control points (unscaled) of the optimum; ``w_star`` (M,) linearises the jerk.

        Rows are generated lazily: the velocity rows, and those at least half active at
        ``x_ref`` (control points, unscaled) go in first; the LP is then re-solved (warm,
        dual simplex) with every row the solution breaks until it breaks none. Most of the
        ~16 rows a grid point has are far from active, so this LP is a few times smaller.
        """
        if w_star is None:
            A, lo, hi = self.static, self.static_lo, self.static_hi
        else:
            ws = np.maximum(w_star, 1e-12 * self.w_ref)
            rs = np.sqrt(ws)[:, None]
            rows, los, his = [self.static], [self.static_lo], [self.static_hi]
            for k, i in enumerate(self.ax):
                jm = self.lim[2, i]
                lin = (jm / (2.0 * ws))[:, None] * self.N0
                Jr = self.J[k] * rs
                sc = self.w_ref / (1.5 * jm)
                rows += [(Jr + lin) * sc, (lin - Jr) * sc]
                los += [np.full(ws.size, -np.inf)] * 2
                his += [np.ones(ws.size)] * 2
            A, lo, hi = np.vstack(rows), np.concatenate(los), np.concatenate(his)
        A = np.where(np.abs(A) < 1e-13 * np.max(np.abs(A), axis=1, keepdims=True), 0.0, A)
        take = np.zeros(A.shape[0], dtype=bool)
        take[: self.n_velocity] = True
        if x_ref is None:
            take[:] = True
        else:
            act = A @ (x_ref / self.w_ref)
            take |= (act > 0.5 * hi) | (act < 0.5 * lo)
        h = self.h
        h.clearModel()
        h.passModel(self._lp(A[take], lo[take], hi[take], cost))
        self.solves += 1
        for _ in range(A.shape[0]):
            h.run()
            self.runs += 1
            status = h.getModelStatus()
            if status != highspy.HighsModelStatus.kOptimal:
                raise ToppError(f"HiGHS: {h.modelStatusToString(status)}")
            x = np.asarray(h.getSolution().col_value)
            act = A @ x
            add = ~take & ((act > hi + 1e-9) | (act < lo - 1e-9))
            if not add.any():
                break
            add |= ~take & ((act > 0.9 * hi) | (act < 0.9 * lo))
            csr = _sparse().csr_matrix(A[add])
            h.addRows(int(add.sum()), lo[add], hi[add], csr.nnz, csr.indptr, csr.indices, csr.data)
            take |= add
        self.rows_used = int(take.sum())
        self.rows_total = int(A.shape[0])
        return x * self.w_ref

    def _lp(self, A, lo, hi, cost) -> highspy.HighsLp:
        csc = _sparse().csc_matrix(A)
        lp = highspy.HighsLp()
        lp.num_col_ = self.n
        lp.num_row_ = A.shape[0]
        lp.col_cost_ = self.cost if cost is None else -cost / np.max(np.abs(cost))
        lp.col_lower_ = np.zeros(self.n)
        lp.col_upper_ = self.upper
        lp.row_lower_ = lo
        lp.row_upper_ = hi
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_ = csc.indptr
        lp.a_matrix_.index_ = csc.indices
        lp.a_matrix_.value_ = csc.data
        return lp


def solve_topp(
    path: Path,
    lim: np.ndarray,
    *,
    formulation: str = "holeseq",
    reparam: str = "auto",
    objective: str = "time",
    control_points: int = CONTROL_POINTS,
    grid_per_span: int = GRID_PER_SPAN,
    slp_tol: float = SLP_TOL,
    slp_max: int = SLP_MAX,
    verify_factor: int = VERIFY_FACTOR,
    refine_max: int = REFINE_MAX,
    jerk: bool = True,
) -> ToppResult:
    """The time-optimal law ``w(s)`` along ``path`` under limits ``lim`` (3, 5) (see the
    module docstring for the two formulations and the options).

    ``jerk=False`` drops the jerk limits: then the optimum is the largest ``w`` pointwise,
    which one LP with the thesis' objective finds (``w = 0`` at the ends, ``s = u``, the
    exact time integral); this is what `toppra` computes, for the tests.

    ``reparam="auto"`` takes the s3 law where it already meets the joint-space bound s1
    (nothing is faster), and otherwise the smooth step, falling back on the s3 law if that
    came out slower than s3 (short moves whose s3 law is near-optimal).

    Returns
    -------
    ToppResult
        ``holeseq``: a duration [s] that keeps every limit on a grid ``verify_factor``
        times finer than the LP's, never above the s3 law's.
        ``thesis``: the duration of eq. (4.43), the law as the thesis computed it.
    """

    for name, value, known in (
        ("formulation", formulation, FORMULATIONS),
        ("reparam", reparam, REPARAMS),
        ("objective", objective, OBJECTIVES),
    ):
        if value not in known:
            raise ValueError(f"unknown s4 {name} {value!r} (known: {', '.join(known)})")
    if control_points < DEGREE + 3:
        raise ValueError(f"s4 control_points must be >= {DEGREE + 3}, got {control_points}")
    opts = dict(
        control_points=control_points,
        grid_per_span=grid_per_span,
        slp_tol=slp_tol,
        slp_max=slp_max,
        verify_factor=verify_factor,
        refine_max=refine_max,
    )
    if not jerk:
        return _solve(path, lim, formulation, "none", "area", None, **opts, jerk=False)
    if formulation == "thesis":
        return _solve(path, lim, "thesis", "none", "area", None, **{**opts, "slp_max": 1})
    s3 = None
    if reparam in ("auto", "s3"):
        s3 = kernels.s3_plan(path.params, lim, *_S3_KNOBS)
    if reparam != "auto":
        return _solve(path, lim, formulation, reparam, objective, s3, **opts)
    T3 = s3[2]
    q = path.evaluate([0.0, 1.0])[0]
    T1 = float(kernels.s1_time(q[1] - q[0], lim))
    if T3 <= T1 * (1.0 + S1_TOL):
        return _solve(path, lim, formulation, "s3", objective, s3, **opts)
    res = _solve(path, lim, formulation, "smoothstep", objective, None, **opts)
    if res.duration > T3:
        alt = _solve(path, lim, formulation, "s3", objective, s3, **opts)
        for key in ("lp_solves", "highs_runs"):
            alt.info[key] += res.info[key]
        res = alt if alt.duration < res.duration else res
    return res


def _solve(
    path: Path,
    lim: np.ndarray,
    formulation: str,
    reparam: str,
    objective: str,
    s3: tuple | None,
    *,
    control_points: int,
    grid_per_span: int,
    slp_tol: float,
    slp_max: int,
    verify_factor: int,
    refine_max: int,
    jerk: bool = True,
) -> ToppResult:
    thesis = formulation == "thesis"
    if not jerk:
        lim = lim.copy()
        lim[2] = np.inf
    n = control_points
    knots = _knots(n)
    info: dict = {"formulation": formulation, "reparam": reparam, "objective": objective}
    info.update(lp_solves=0, highs_runs=0, slp_rounds=0, refinements=0)

    start = None  # a feasible law to start from, and its time
    if reparam == "s3":
        f, g, T3 = s3
        if T3 == 0.0:
            return ToppResult(knots, np.zeros(n), _Identity(), 0.0, info)
        rp: _Reparam = _S3Law(f, g, T3)
        start = np.full(n, 1.0 / T3**2)
        info["s3_time_s"] = T3
    else:
        rp = _SmoothStep() if reparam == "smoothstep" else _Identity()

    n_grid = (n - DEGREE) * grid_per_span + 1
    s_fine, *Fb = _basis(n, (n_grid - 1) * verify_factor + 1)
    F = _path_in_s(path, s_fine, rp)
    if np.max(np.abs(F[0])) == 0.0:
        return ToppResult(knots, np.zeros(n), rp, 0.0, info)
    upper = np.full(n, np.inf)
    if rp.rest_ends:  # w(0) = alpha_0: the jerk at a rest end, |Q3| w^(3/2) <= j_max, is exact
        for k in (0, -1):
            q3 = np.abs(F[2][k])
            with np.errstate(divide="ignore"):
                upper[k] = np.min((lim[2] / q3) ** (2.0 / 3.0))
    else:
        upper[0] = upper[-1] = 0.0

    def time_of(alpha, s_grid=None) -> float:
        if rp.rest_ends:
            return _gauss_time(alpha)
        if thesis:
            return _thesis_time(s_grid, _bspline(knots, alpha, DEGREE)(s_grid))
        return _singular_time(knots, alpha)

    idx = np.arange(0, s_fine.size, verify_factor)  # the LP grid among the samples
    ref, ref_t = start, (time_of(start) if start is not None else np.inf)
    ratio = 1.0
    for refine in range(refine_max + 1):
        B = [b[idx] for b in Fb]
        Q = [q[idx] for q in F]
        with np.errstate(divide="ignore"):
            vb = np.min(lim[0] ** 2 / np.maximum(Q[0] ** 2, 1e-300), axis=1)
        w_ref = float(np.median(vb[np.isfinite(vb)])) if np.any(np.isfinite(vb)) else 1.0
        lp = _LP(*Q, *B, _gauss_basis(n)[1] @ _gauss_basis(n)[0], lim, w_ref, upper)
        if ref is None:
            ref = lp.solve(None)
            info["time_without_jerk_s"] = time_of(ref, s_fine[idx])
            ref_t = np.inf if jerk else info["time_without_jerk_s"]  # feasible without jerk
        best, best_t = ref, ref_t
        for _ in range(slp_max if jerk else 0):
            cost = _time_gradient(best) if objective == "time" and np.isfinite(best_t) else None
            alpha = lp.solve(B[0] @ best, cost, best)
            if cost is not None:
                alpha = _line_search(best, alpha)
            t = time_of(alpha, s_fine[idx])
            info["slp_rounds"] += 1
            gain = best_t - t
            if t < best_t:
                best, best_t = alpha, t
            if not gain > slp_tol * best_t:
                break
        info["lp_solves"] += lp.solves
        info["highs_runs"] += lp.runs
        ratio, worst = _ratios(F, Fb, best, lim)
        ref, ref_t = best, best_t
        if thesis or ratio <= 1.0 + SLIP_TOL or refine == refine_max:
            break
        # a limit slipped between grid points: those samples join the grid
        idx = np.union1d(idx, np.flatnonzero(worst > 1.0 + SLIP_TOL))
        ref_t = np.inf  # infeasible on the refined grid
        if not jerk:
            ref = None
        info["refinements"] += 1
    alpha = best
    info["grid_points"] = int(idx.size)
    info["peak_ratio"] = ratio
    if thesis:
        info["time_eq_4_43_s"] = best_t
        info["time_exact_s"] = _singular_time(knots, alpha)
        w1 = float(_bspline(knots, alpha, DEGREE)(0.0, 1))
        info["start_acceleration"] = (0.5 * path.evaluate([0.0])[1][0] * w1).tolist()
        return ToppResult(knots, alpha, rp, best_t, info)
    if ratio > 1.0:  # stretch time into the limits
        alpha = alpha / ratio**2
    info["stretch"] = max(ratio, 1.0)
    T = time_of(alpha, s_fine[idx])
    if start is not None and T > time_of(start):
        alpha, T = start, time_of(start)  # (never seen) the s3 law is the better one
        info["kept_start"] = True
    return ToppResult(knots, alpha, rp, T, info)


def plan_s4(machine: Machine, path: Path, **options):
    """Strategy s4 on ``path`` (see this module); options go to `solve_topp`."""

    canon = canonical(machine, path)
    res = solve_topp(canon, machine.limits, **options)
    sampler = _Sampler(res, path, canon is not path)
    return Plan("s4", path, float(res.duration), sampler, dict(res.info))


class _Sampler:
    """``u, q, q_dot, q_ddot, q_dddot`` at times ``t``: ``s(t)`` by cubic Hermite
    interpolation of the time integral on a fine grid (``ds/dt = sqrt(w)`` is known)."""

    def __init__(self, res: ToppResult, path: Path, flip: bool, n: int = 4001):
        self.res, self.path, self.flip = res, path, flip
        if res.duration == 0.0:
            return
        s = np.linspace(0.0, 1.0, n)
        x, wt = np.polynomial.legendre.leggauss(4)
        if not res.reparam.rest_ends:  # w = 0 at the ends: cluster the nodes there
            s = 0.5 - 0.5 * np.cos(np.pi * s)
        a, b = s[:-1, None], s[1:, None]
        mid = 0.5 * (b - a) * x + 0.5 * (b + a)
        w = np.maximum(res.w(mid.ravel()).reshape(mid.shape), 1e-300)
        t = np.concatenate([[0.0], np.cumsum(np.sum(0.5 * (b - a) * wt / np.sqrt(w), axis=1))])
        self.s, self.t = s, t * (res.duration / t[-1])
        self.sd = np.sqrt(np.maximum(res.w(s), 0.0))

    def _s_at(self, t):
        k = np.clip(np.searchsorted(self.t, t) - 1, 0, self.t.size - 2)
        t0, h = self.t[k], self.t[k + 1] - self.t[k]
        x = np.where(h > 0, (t - t0) / np.where(h > 0, h, 1.0), 0.0)
        h00, h10 = 2 * x**3 - 3 * x**2 + 1, x**3 - 2 * x**2 + x
        h01, h11 = -2 * x**3 + 3 * x**2, x**3 - x**2
        s = h00 * self.s[k] + h10 * h * self.sd[k] + h01 * self.s[k + 1]
        return np.clip(s + h11 * h * self.sd[k + 1], 0.0, 1.0)

    def __call__(self, t):

        res, T = self.res, self.res.duration
        if T == 0.0:
            z = np.zeros_like(t)
            return chain(self.path, np.where(t > 0, 1.0, 0.0), z, z, z)
        s = self._s_at(T - t if self.flip else t)
        w0, w1, w2 = res.w(s), res.w(s, 1), res.w(s, 2)
        sd = np.sqrt(np.maximum(w0, 0.0))
        sdd, sddd = 0.5 * w1, 0.5 * w2 * sd
        g, g1, g2, g3 = res.reparam(s)
        u, ud = g, g1 * sd
        udd = g2 * sd**2 + g1 * sdd
        uddd = g3 * sd**3 + 3 * g2 * sd * sdd + g1 * sddd
        if self.flip:  # the reverse of the canonical move: u -> 1 - u, t -> T - t
            u, udd = 1.0 - u, -udd
        return chain(self.path, u, ud, udd, uddd)
