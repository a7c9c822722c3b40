"""Strategy s4 (time-optimal LP): bounds by s1 and s3, limits kept in time, toppra agreement."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from holeseq import Machine, make_path, travel_time
from holeseq.motion import trajectory
from holeseq.motion.topp import solve_topp

M = Machine.default()
PATHS = ["tcp-great-circle", "tcp-axes-linear", "joint"]


def _move(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    L = 10 ** rng.uniform(-1.0, 2.5)
    p0 = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-60, 60), rng.uniform(-180, 180)]
    d = rng.normal(size=3)
    d /= np.linalg.norm(d)
    p1 = np.r_[
        p0[:3] + d * L, np.clip(p0[3] + 20 * rng.normal(), -100, 100), p0[4] + 40 * rng.normal()
    ]
    return p0, p1


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**32 - 1), path=st.sampled_from(PATHS))
def test_s1_le_s4_le_s3(seed, path):
    p0, p1 = _move(np.random.default_rng(seed))
    t1 = travel_time(M, p0, p1, "s1")
    t3 = travel_time(M, p0, p1, "s3", path)
    t4 = travel_time(M, p0, p1, "s4", path)
    assert t1 * (1 - 1e-9) <= t4 <= t3 * (1 + 1e-12)


def test_s4_beats_s3_on_a_tool_path():
    # a tilting move: the s-curve on u is far from what the axes could do
    p0, p1 = np.array([0, 0, 0, 30, 0.0]), np.array([30, 20, 5, 35, 20.0])
    t3 = travel_time(M, p0, p1, "s3")
    t4 = travel_time(M, p0, p1, "s4")
    assert t4 < 0.97 * t3


@pytest.mark.parametrize("path", PATHS)
def test_limits_kept_in_time(path):
    """Sampled every 20 us (far finer than the LP grid), no axis exceeds a limit by 1 %,
    and one of them touches it (time-optimal: something must limit)."""
    rng = np.random.default_rng(11)
    for _ in range(4):
        p0, p1 = _move(rng)
        tr = trajectory(M, p0, p1, "s4", path, dt=2e-5)
        peak = max(max(r.values()) for r in tr.peak_ratios().values())
        assert peak <= 1.01
        assert peak >= 0.98
        # the samples integrate to the move: the sampler and the duration agree
        assert np.allclose(tr.axes[-2], tr.axes[-1], atol=1e-3 * (1 + np.abs(tr.axes[-1])))
        assert np.allclose(tr.velocity[[0, -1]], 0.0, atol=1e-6 * M.max_velocity)


def test_numeric_derivatives_match_the_samples():
    p0, p1 = np.array([0, 0, 0, 30, 0.0]), np.array([30, 20, 5, 35, 20.0])
    tr = trajectory(M, p0, p1, "s4", dt=1e-4)
    v_num = np.gradient(tr.axes, tr.t, axis=0)
    a_num = np.gradient(tr.velocity, tr.t, axis=0)
    inner = slice(5, -5)
    assert np.allclose(v_num[inner], tr.velocity[inner], atol=2e-3 * M.max_velocity)
    assert np.allclose(a_num[inner], tr.acceleration[inner], atol=2e-2 * M.max_acceleration)


def test_reverse_move_same_time_and_mirrored_profile():
    p0, p1 = np.array([3, -2, 1, 20, 10.0]), np.array([40, 25, -5, 40, 80.0])
    a = trajectory(M, p0, p1, "s4", dt=1e-3)
    b = trajectory(M, p1, p0, "s4", dt=1e-3)
    assert a.duration == b.duration
    assert np.allclose(a.axes[0], b.axes[-1]) and np.allclose(a.axes[-1], b.axes[0])
    n = min(len(a.t), len(b.t)) // 2
    assert np.allclose(a.velocity[n], -b.velocity[len(b.t) - 1 - n], rtol=0.05, atol=0.5)


def test_no_move_takes_no_time():
    p = np.array([1, 2, 3, 10, 20.0])
    assert travel_time(M, p, p, "s4") == 0.0
    tr = trajectory(M, p, p, "s4")
    assert tr.duration == 0.0 and np.allclose(tr.axes, M.to_machine(p))


class _ToppraPath:
    """Our path as toppra's geometric path (u in [0, 1], machine axes)."""

    def __new__(cls, path):
        from toppra.interpolator import AbstractGeometricPath

        class P(AbstractGeometricPath):
            def __call__(self, ss, order=0):
                return path.evaluate(np.atleast_1d(ss))[order]

            @property
            def dof(self):
                return 5

            @property
            def path_interval(self):
                return np.array([0.0, 1.0])

            @property
            def waypoints(self):
                return None

        return P()


def test_without_jerk_agrees_with_toppra():
    ta = pytest.importorskip("toppra")
    from toppra import algorithm, constraint

    ta.setup_logging("WARNING")
    lim = M.limits
    rng = np.random.default_rng(3)
    for _ in range(6):
        p0, p1 = _move(rng)
        path = make_path(M, p0, p1, "tcp-great-circle")
        vc = constraint.JointVelocityConstraint(np.column_stack([-lim[0], lim[0]]))
        ac = constraint.JointAccelerationConstraint(
            np.column_stack([-lim[1], lim[1]]),
            discretization_scheme=constraint.DiscretizationType.Interpolation,
        )
        inst = algorithm.TOPPRA(
            [vc, ac],
            _ToppraPath(path),
            gridpoints=np.linspace(0, 1, 1001),
            parametrizer="ParametrizeConstAccel",
        )
        ref = inst.compute_trajectory(0, 0).duration
        ours = solve_topp(path, lim, jerk=False, control_points=48).duration
        assert abs(ours / ref - 1) <= 0.01
        # with the jerk limit the move can only be slower
        assert solve_topp(path, lim).duration >= ours * (1 - 1e-9)


def test_thesis_formulation_is_reported_as_computed():
    p0, p1 = np.array([0, 0, 0, 30, 0.0]), np.array([5, 2, 0.5, 32, 4.0])
    path = make_path(M, p0, p1)
    res = solve_topp(path, M.limits, formulation="thesis")
    info = res.info
    assert info["lp_solves"] == 2 and res.duration == info["time_eq_4_43_s"]
    # eq. (4.43) takes the u^(-1/2) ends as rectangles: below the exact integral
    assert info["time_exact_s"] > res.duration
    # w = 0 at the ends with w' != 0: the acceleration steps at the start
    assert max(abs(a) for a in info["start_acceleration"]) > 0.1 * M.max_acceleration.min()
    # and it is faster than physically possible (below the joint-space bound s1)
    assert res.duration < travel_time(M, p0, p1, "s1")


def test_sequential_lp_never_worse():
    p0, p1 = np.array([0, 0, 0, 30, 0.0]), np.array([30, 20, 5, 35, 20.0])
    path = make_path(M, p0, p1)
    one = solve_topp(path, M.limits, reparam="smoothstep", slp_max=1).duration
    many = solve_topp(path, M.limits, reparam="smoothstep").duration
    assert many <= one * (1 + 1e-12)


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"formulation": "cvx"}, "unknown s4 formulation 'cvx'"),
        ({"reparam": "cubic"}, "unknown s4 reparam 'cubic'"),
        ({"objective": "energy"}, "unknown s4 objective 'energy'"),
        ({"control_points": 5}, "s4 control_points must be >= 7, got 5"),
    ],
)
def test_bad_options(kw, match):
    path = make_path(M, np.zeros(5), np.ones(5))
    with pytest.raises(ValueError, match=match):
        solve_topp(path, M.limits, **kw)
