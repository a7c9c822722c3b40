import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq import Machine, travel_time
from holeseq.motion import trajectory
from holeseq.motion.scurve import scurve_time
from holeseq.motion.trajectory import move_plan

from ..helpers import M_OFF, random_moves, ruckig_duration

M = Machine.default()
PATHS = ["tcp-great-circle", "tcp-axes-linear", "joint"]


def ratios(traj):
    m = traj.machine
    return (
        np.max(np.abs(traj.velocity) / m.max_velocity, axis=0),
        np.max(np.abs(traj.acceleration) / m.max_acceleration, axis=0),
        np.max(np.abs(traj.jerk) / m.max_jerk, axis=0),
    )


def fine(machine, p0, p1, strategy, path="tcp-great-circle", n=6000):
    T = travel_time(machine, p0, p1, strategy, path)
    return trajectory(machine, p0, p1, strategy, path, dt=max(T / n, 1e-7))


def test_s1_is_slowest_axis_and_ruckig():
    for p0, p1 in random_moves(40, seed=1):
        q0, q1 = M.to_machine(p0), M.to_machine(p1)
        dq = q1 - q0
        dq[4] = (dq[4] + 180) % 360 - 180
        slowest = max(
            scurve_time(abs(dq[i]), M.max_velocity[i], M.max_acceleration[i], M.max_jerk[i])
            for i in range(5)
        )
        t = travel_time(M, p0, p1, "s1")
        assert t == pytest.approx(slowest, rel=1e-12)
        ref = ruckig_duration(np.abs(dq), M.max_velocity, M.max_acceleration, M.max_jerk, dofs=5)
        assert t == pytest.approx(ref, rel=1e-9)


def test_s1_trajectory_synchronised_within_limits():
    p0, p1 = [0, 0, 0, 10, 0], [20, 10, -3, 40, 60]
    tr = fine(M, p0, p1, "s1")
    v, a, j = ratios(tr)
    assert max(v.max(), a.max(), j.max()) <= 1 + 1e-9
    # every moving axis starts and stops together
    moving = np.abs(tr.axes[-1] - tr.axes[0]) > 0
    assert np.all(np.abs(tr.velocity[-2, moving]) < np.abs(tr.velocity).max(axis=0)[moving] * 0.05)


@pytest.mark.parametrize("path", PATHS)
def test_s1_is_a_lower_bound_of_s3(path):
    for p0, p1 in random_moves(60, seed=2):
        assert travel_time(M_OFF, p0, p1, "s1") <= travel_time(M_OFF, p0, p1, "s3", path) * (
            1 + 1e-9
        )


@pytest.mark.parametrize("path", PATHS)
def test_s3_respects_and_touches_limits(path):
    for p0, p1 in random_moves(25, seed=3):
        tr = fine(M_OFF, p0, p1, "s3", path)
        v, a, j = ratios(tr)
        peak = max(v.max(), a.max(), j.max())
        assert peak <= 1 + 1e-3, (p0, p1, v, a, j)
        assert peak >= 0.98, (p0, p1, v, a, j)


def test_s3_near_pole_takes_longer_not_nan():
    times = []
    for miss in (20.0, 5.0, 2.0, 1.0):
        # great circles passing the pole at `miss` degrees
        p0, p1 = [0, 0, 0, 30, -90 + miss], [0, 0, 0, 30, 90 - miss]
        times.append(travel_time(M, p0, p1, "s3"))
    assert all(np.isfinite(times))
    assert times == sorted(times)
    tr = fine(M, [0, 0, 0, 30, -89], [0, 0, 0, 30, 89], "s3")
    assert max(r.max() for r in ratios(tr)) <= 1 + 1e-3


def test_analytic_rates_match_differences_of_samples():
    for strategy in ("s1", "s2", "s3"):
        for p0, p1 in random_moves(5, seed=4):
            tr = fine(M_OFF, p0, p1, strategy, n=20000)
            t = tr.t
            dt = t[1] - t[0]
            pairs = (
                (tr.axes, tr.velocity, tr.acceleration),
                (tr.velocity, tr.acceleration, tr.jerk),
            )
            for pos, rate, nxt in pairs:
                fd = np.gradient(pos, t, axis=0)
                # central differences are exact to O(dt^2) but for a jump of the next
                # derivative (the jerk switches), which costs up to |next| * dt
                tol = 1e-4 * np.abs(rate).max(axis=0) + np.abs(nxt).max(axis=0) * dt + 1e-12
                assert np.all(np.abs(fd[2:-2] - rate[2:-2]) <= tol), strategy


def test_s2_is_faster_than_s3_only_by_breaking_a_limit():
    # s2 is an s-curve on u like s3; s3 is the fastest one within the limits. So where s2
    # is faster, it breaks a limit, and stretched in time until it keeps them all (eq. 4.13
    # is homogeneous: velocity ~ 1/k, acceleration ~ 1/k^2, jerk ~ 1/k^3) it is no faster.
    faster = 0
    for p0, p1 in random_moves(80, seed=5):
        t2 = travel_time(M, p0, p1, "s2")
        t3 = travel_time(M, p0, p1, "s3")
        if t2 < t3 * (1 - 1e-6):
            faster += 1
            v, a, j = ratios(fine(M, p0, p1, "s2"))
            assert max(v.max(), a.max(), j.max()) > 1, (p0, p1, t2, t3)
            stretch = max(v.max(), np.sqrt(a.max()), np.cbrt(j.max()))
            assert t2 * stretch >= t3 * (1 - 1e-4), (p0, p1, t2, t3, stretch)
    assert faster > 0  # the comparison is not vacuous


def test_joint_path_s2_equals_s3():
    for p0, p1 in random_moves(20, seed=6):
        t2 = travel_time(M, p0, p1, "s2", "joint")
        t3 = travel_time(M, p0, p1, "s3", "joint")
        assert t3 == pytest.approx(t2, rel=2e-4)


def test_trajectory_ends_exactly_at_holes():
    p0, p1 = np.array([1, 2, 3, 20, 170]), np.array([-4, 5, 1, 35, -175])
    for strategy in ("s1", "s2", "s3"):
        tr = trajectory(M_OFF, p0, p1, strategy, dt=0.002)
        assert tr.t[0] == 0 and tr.t[-1] == tr.duration
        np.testing.assert_array_equal(tr.axes[0], M_OFF.to_machine(p0))
        np.testing.assert_array_equal(tr.workpiece[0], p0)
        np.testing.assert_array_equal(tr.axes[-1, :4], M_OFF.to_machine(p1)[:4])
        assert (tr.axes[-1, 4] - p1[4]) % 360 == 0
        np.testing.assert_array_equal(tr.workpiece[-1, :4], p1[:4])
        assert tr.u[0] == 0 and tr.u[-1] == 1
        assert tr.duration == travel_time(M_OFF, p0, p1, strategy)
        assert np.all(np.diff(tr.t) > 0) and np.diff(tr.t)[:-1] == pytest.approx(0.002)


def test_zero_move():
    p = [1, 2, 3, 20, 30]
    for strategy in ("s1", "s2", "s3"):
        assert travel_time(M, p, p, strategy) == 0.0
        # a displacement far below any machine's resolution is standstill, not an overflow
        assert travel_time(M, [0, 0, 0, 0, 0], [0, 0, 5.7e-307, 0, 0], strategy) == 0.0
        tr = trajectory(M, p, p, strategy)
        assert tr.t.tolist() == [0.0] and np.all(np.isfinite(tr.axes))


def test_unknown_names():
    with pytest.raises(ValueError, match="unknown strategy 's9'"):
        travel_time(M, [0] * 5, [1] * 5, "s9")
    with pytest.raises(ValueError, match="unknown path 'arc'"):
        travel_time(M, [0] * 5, [1] * 5, "s3", "arc")


def test_s3_beats_or_matches_the_thesis_bisection_start():
    # s3 starts from the s2 limits; when s2 happens to be feasible, s3 is never slower
    for p0, p1 in random_moves(30, seed=7):
        pl2 = move_plan(M, p0, p1, "s2")
        tr2 = fine(M, p0, p1, "s2")
        if max(r.max() for r in ratios(tr2)) <= 1.0:
            assert travel_time(M, p0, p1, "s3") <= pl2.duration * (1 + 1e-6)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.floats(-100, 100),
    st.floats(-360, 360),
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.floats(-100, 100),
    st.floats(-360, 360),
    st.sampled_from(PATHS),
)
def test_every_strategy_finite_and_ordered(xyz0, b0, c0, xyz1, b1, c1, path):
    p0, p1 = [*xyz0, b0, c0], [*xyz1, b1, c1]
    t1 = travel_time(M, p0, p1, "s1")
    t2 = travel_time(M, p0, p1, "s2", path)
    t3 = travel_time(M, p0, p1, "s3", path)
    assert all(np.isfinite([t1, t2, t3]))
    assert t1 <= t3 * (1 + 1e-9)
