import numpy as np

from holeseq import Machine, make_path
from holeseq.motion import kernels
from holeseq.motion.spec import Knobs
from holeseq.motion.timing import GRID_POINTS, plan

from ..helpers import random_moves

M = Machine.default()
# a finer s3 search than the default (more fixed-point steps, a smaller last step)
FINE = Knobs(fp_iters=6, shape_tol=4e-3)


def _grid(path):
    D = np.empty((3, GRID_POINTS, 5))
    kernels.path_grid(path.params, GRID_POINTS, D)
    return D


def test_s3_search_close_to_dense_optimum():
    """The default pattern search against a dense grid of shapes on the same model."""
    gaps = []
    for p0, p1 in random_moves(40, seed=11):
        path = make_path(M, p0, p1)
        D = _grid(path)
        lam = kernels.s3_shape(D, M.limits, FINE.fp_iters, FINE.step0, FINE.shape_tol, FINE.g_min)[
            2
        ]
        ref = kernels.s3_dense(D, M.limits, 30)[2]
        assert lam >= ref * (1 - 1e-12)  # the reference includes the default search
        gaps.append(lam / ref - 1)
    assert np.mean(gaps) < 1e-3 and np.max(gaps) < 2e-2


def test_time_scaling_is_exact():
    """Stretching the normalised profile by lam divides v, a, j ratios by lam, lam^2, lam^3."""
    path = make_path(M, [0, 0, 0, 20, 0], [30, 10, -2, 45, 60])
    pl = plan(M, path, "s3")
    f, g = pl.info["shape_f"], pl.info["shape_g"]
    D = _grid(path)
    work = np.empty((4, 5))
    kernels.shape_ratios(D, 1 / M.limits, f, g, work)
    r = work[0, :3]
    lam = pl.duration
    assert max(r[0] / lam, r[1] / lam**2, r[2] / lam**3) <= 1 + 1e-3
    assert max(r[0] / lam, r[1] / lam**2, r[2] / lam**3) >= 0.98


def _single_pass(P, grid_points, knobs, samples):
    """`s3_plan`'s first pass alone (no search again on a finer grid)."""
    w = np.empty(kernels.CHECK_ROWS * kernels.BATCH)
    return kernels._search_checked(P, M.limits, grid_points, *knobs, samples, w)


def test_exact_check_stretches_when_grid_is_coarse():
    """With a 5-point grid the model misses peaks; the exact check restores the limits."""
    path = make_path(M, [0, 0, 0, 5, -80], [10, 0, 0, 40, 80])
    knobs = (FINE.fp_iters, FINE.step0, FINE.shape_tol, FINE.g_min)
    f, g, lam_model = kernels.s3_plan(path.params, M.limits, 5, *knobs, 0)  # 5 grid points
    f2, g2, lam, rho = _single_pass(path.params, 5, knobs, 256)  # 256 exact checks
    assert (f, g) == (f2, g2) and rho > kernels.RETRY_STRETCH
    # (a limit reached to 1e-6: the peaks are refined by `_zoom_peaks`' parabolic steps;
    # 6.8e-10 here, 1.02e-5 with the halving before them, 7.3e-6 with a golden-section search)
    assert kernels.exact_ratio(path.params, M.limits, f, g, lam, 2048) <= 1 + 1e-6
    assert lam >= lam_model


def test_lower_bounds_hold():
    """The pruning bounds never exceed the times they bound (s1 for all; s2/s3 for the
    s-curve family's own bound)."""
    from holeseq import travel_time
    from holeseq.motion.spec import TimingSpec

    ka = TimingSpec("s3", "tcp-great-circle").pack(M)
    kind, K, pole, lim = ka.kind, ka.K, ka.pole_limit, ka.limits
    tighter = 0
    for p0, p1 in random_moves(120, seed=12, spread=10.0):
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        t3 = travel_time(M, p0, p1, "s3")
        t2 = travel_time(M, p0, p1, "s2")
        t1 = travel_time(M, p0, p1, "s1")
        vb = kernels.path_time_bound(kind, p0, p1, K, pole, lim)
        sb = kernels.s3_candidate_bound(kind, p0, p1, K, pole, lim)
        assert t1 <= vb * (1 + 1e-12) and vb <= sb
        assert sb <= t3 * (1 + 1e-9) and sb <= t2 * (1 + 1e-9)
        tighter += sb > vb * (1 + 1e-6)
    assert tighter > 10  # the s-curve bound adds something


# panel moves (the sample panel of 1500 holes, default machine) whose narrow peak of the
# stretch lay below four higher sampled maxima: s3 was 2.55 %, 0.70 % and 2.4 % short of what
# a check of 2048 samples needs
NARROW_PEAK_MOVES = [
    ([91.765, -67.037, -6.48, -43.423, 126.16], [-14.118, 56.586, -4.605, -9.304, -90.0]),
    ([98.824, 84.376, -10.323, -13.95, -90.0], [91.765, -147.904, -32.787, -55.178, 119.607]),
    ([-112.941, 138.205, -28.442, 59.334, 44.607], [-21.176, -24.829, -0.882, -37.972, 131.238]),
]


# panel moves (as above) from near the pole (b ~ 1.2 deg), where the C axis swings at the
# start: its |q'| peaks at u < 1/64, between the 17-point grid's first two points, so one pass
# chose its shape for a model without the peak and the check stretched it 3.2, 3.3 and 9.1
# times: 27.50, 22.43 and 67.97 s. Searched again on 65 points: 15.52, 12.60 and 41.19 s, what
# 129 and 257 points give too.
POLE_MOVES = [
    ([112.941, 138.177, -28.43, 59.33, 44.605], [42.353, -7.12, -0.072, 1.166, -90.0]),
    ([84.706, 77.496, -8.687, -52.318, -140.693], [-42.353, -7.078, -0.072, -1.159, 90.0]),
    ([63.529, -147.899, -32.784, 55.177, -60.393], [70.588, 7.09, -0.072, 1.161, 90.0]),
]


def test_s3_searches_again_where_the_check_stretched():
    from holeseq.motion.plan import canonical

    k = Knobs()
    knobs = (k.fp_iters, k.step0, k.shape_tol, k.g_min)
    fine_points = kernels.RETRY_FACTOR * (k.grid_points - 1) + 1  # the second pass' grid
    for p0, p1 in POLE_MOVES:
        P = canonical(M, make_path(M, np.array(p0), np.array(p1))).params
        _, _, one, rho = _single_pass(P, k.grid_points, knobs, k.verify_samples)
        f, g, lam = kernels.s3_plan(P, M.limits, k.grid_points, *knobs, k.verify_samples)
        fine = _single_pass(P, fine_points, knobs, k.verify_samples)[2]
        assert rho > 3.0 and lam < 0.65 * one
        assert lam == fine
        assert kernels.exact_ratio(P, M.limits, f, g, lam, 2048) < 1.002


def test_s3_search_again_never_lengthens():
    """A second pass replaces the first only when shorter; a move the check stretched by at
    most `RETRY_STRETCH` keeps its first pass to the last bit."""
    from holeseq.motion.plan import canonical

    k = Knobs()
    knobs = (k.fp_iters, k.step0, k.shape_tol, k.g_min)
    fine_points = kernels.RETRY_FACTOR * (k.grid_points - 1) + 1
    # one of the 495 retried moves among 20 000 panel moves whose second pass is longer
    # (4.618 s against 4.520 s, stretched 1.055 times)
    longer = ([14.118, 35.445, -1.799, 5.812, 90.0], [-63.529, -80.927, -9.485, 32.589, -21.825])
    P = canonical(M, make_path(M, *(np.array(p) for p in longer))).params
    first = _single_pass(P, k.grid_points, knobs, k.verify_samples)
    fine = _single_pass(P, fine_points, knobs, k.verify_samples)
    assert first[3] > kernels.RETRY_STRETCH and fine[2] > first[2]
    assert kernels.s3_plan(P, M.limits, k.grid_points, *knobs, k.verify_samples) == first[:3]
    retried = 0
    for p0, p1 in random_moves(150, seed=23, spread=20.0) + POLE_MOVES:
        P = canonical(M, make_path(M, np.asarray(p0, float), np.asarray(p1, float))).params
        f1, g1, one, rho = _single_pass(P, k.grid_points, knobs, k.verify_samples)
        f, g, lam = kernels.s3_plan(P, M.limits, k.grid_points, *knobs, k.verify_samples)
        assert lam <= one
        if rho <= kernels.RETRY_STRETCH:
            assert (f, g, lam) == (f1, g1, one)
        retried += rho > kernels.RETRY_STRETCH
    assert retried >= 3


def test_check_comes_close_to_a_dense_check():
    """The default check (32 instants, its highest local maxima refined by Brent's method in
    `_zoom_peaks`) against one of 2048 instants on 400 moves: the moves it leaves short are
    few and by little. (With the halving zoom before it: 34 moves over 1e-5 short, the worst
    2.4e-4, a mean of 4.8e-6; now 4, 3.1e-5 and 2.8e-7.)"""
    from holeseq.motion.plan import canonical

    k = Knobs()
    short = []
    for p0, p1 in random_moves(400, seed=31, spread=20.0):
        P = canonical(M, make_path(M, p0, p1)).params
        f, g, lam = kernels.s3_plan(P, M.limits, k.grid_points, k.fp_iters, k.step0,
                                    k.shape_tol, k.g_min, k.verify_samples)  # fmt: skip
        if lam > 0:
            short.append(kernels.exact_ratio(P, M.limits, f, g, lam, 2048) - 1)
    short = np.maximum(np.array(short), 0.0)
    assert len(short) > 390
    assert np.sum(short > 1e-5) <= 8 and short.max() < 1e-4 and short.mean() < 1e-6


def test_s3_check_finds_narrow_peaks():
    from holeseq.motion.plan import canonical

    k = Knobs()
    for p0, p1 in NARROW_PEAK_MOVES:
        P = canonical(M, make_path(M, np.array(p0), np.array(p1))).params
        f, g, lam = kernels.s3_plan(P, M.limits, k.grid_points, k.fp_iters, k.step0,
                                    k.shape_tol, k.g_min, k.verify_samples)  # fmt: skip
        assert kernels.exact_ratio(P, M.limits, f, g, lam, 2048) < 1.002


def test_batched_stretches_and_grid_are_the_scalar_ones():
    """The check's stretches (`_stretches`: profile states, batched path derivatives, axis
    ratios) and the s3 grid (`path_grid`), over more points than one batch holds, equal the
    pointwise `path_eval` arithmetic to the last bit."""
    from holeseq.motion.paths import BATCH, path_eval
    from holeseq.motion.plan import canonical

    rng = np.random.default_rng(5)
    ilim = 1.0 / M.limits
    q = np.empty((4, 5))
    work = np.empty(kernels.CHECK_ROWS * BATCH)
    for p0, p1 in random_moves(6, 21):
        P = canonical(M, make_path(M, p0, p1)).params
        f, g = rng.uniform(0.2, 1.0), 10 ** rng.uniform(-3, 0)
        tj, ta, _, J = kernels._shape(f, g)
        bd = kernels._boundaries(tj, ta, J)
        s = np.sort(rng.random(2 * BATCH + 9))
        got = np.empty(s.size)
        kernels._stretches(P, ilim, tj, ta, J, bd, s, s.size, work, got)
        for k, sk in enumerate(s):
            u, ud, udd, _ = kernels._profile_t1(tj, ta, J, bd, sk)
            jl = kernels._jerk_at(tj, ta, J, max(sk - 1e-12, 1e-300))
            jr = kernels._jerk_at(tj, ta, J, min(sk + 1e-12, 1.0 - 1e-16))
            path_eval(P, u, q, False, True)
            want = kernels._scale6(*kernels._axes_ratios(q[1], q[2], q[3], ilim, ud, udd, jl, jr))
            assert got[k] == want
        Mg = BATCH + 37
        D = np.empty((3, Mg, 5))
        kernels.path_grid(P, Mg, D)
        for m in range(Mg):
            path_eval(P, m / (Mg - 1.0), q, False, True)
            assert np.array_equal(D[:, m], q[1:])


def test_grid_ratios_in_the_cruise_are_the_axes_loop_to_the_last_bit():
    """`_grid_ratios` takes the cruise's ratios (u_ddot = u_dddot = 0) from the model's
    per-point factors; they equal eq. 4.13's sum over the moving axes, as the loop computes
    it elsewhere, to the last bit; off the cruise the loop itself runs."""
    rng = np.random.default_rng(8)
    ilim = 1.0 / M.limits
    cruises = 0
    for p0, p1 in random_moves(12, 31):
        W = kernels._model(_grid(make_path(M, p0, p1)), ilim)
        for p in range(W.shape[0]):
            for ud, udd, uddd in ((rng.uniform(0.5, 2.0), 0.0, 0.0),
                                  (rng.uniform(0.5, 2.0), -0.0, 0.0),
                                  (rng.uniform(0.5, 2.0), rng.normal(), rng.normal())):  # fmt: skip
                ud2, udu, ud3 = ud * ud, ud * udd, ud * ud * ud
                ra = rj = 0.0
                for c in range(kernels.W_AXES, W.shape[1], 5):
                    ra = max(ra, abs(W[p, c] * udd + W[p, c + 1] * ud2))
                    rj = max(rj, abs(W[p, c + 2] * uddd + W[p, c + 3] * udu + W[p, c + 4] * ud3))
                got = kernels._grid_ratios(W, p, ud, udd, uddd)
                assert got == (W[p, 0] * ud, ra, rj)
                cruises += udd == 0.0 and rj > 0.0
    assert cruises > 100  # the jerk's factor |q'''| is not zero on these paths
