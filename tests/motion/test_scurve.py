import itertools

import numpy as np
import pytest

from holeseq import SCurve, scurve_duration
from holeseq.motion.scurve import reduced_velocity, scurve_time

from ..helpers import ruckig_duration


def random_cases(n, seed):
    rng = np.random.default_rng(seed)
    return (
        10 ** rng.uniform(-4, 3, n),  # [mm]
        10 ** rng.uniform(-1, 3, n),
        10 ** rng.uniform(0, 5, n),
        10 ** rng.uniform(1, 7, n),
    )


def test_hand_worked_cases():
    # L = V = A = J = 1: V reaches neither V nor A: tj = (L / 2J)^(1/3)
    assert scurve_duration(1, 1, 1, 1) == pytest.approx(4 * 0.5 ** (1 / 3), rel=1e-15)
    # L = 10: tj = 1, reaches V = 1 after 2 s, cruises (10 - 2) / 1 = 8 s
    assert scurve_duration(10, 1, 1, 1) == pytest.approx(12.0, rel=1e-15)
    # L = 100, V = 10, A = 2, J = 1: tj = 2, ta = 5 - 2 = 3, accel 7 s covers 70, cruise 3
    assert scurve_duration(100, 10, 2, 1) == pytest.approx(17.0, rel=1e-15)
    assert scurve_duration(0, 1, 1, 1) == 0.0
    assert scurve_duration(-10, 1, 1, 1) == 12.0


def test_cases_classified():
    assert SCurve(1, 1, 1, 1).case == 1
    assert SCurve(30, 10, 2, 1).case == 2
    assert SCurve(10, 1, 1, 1).case == 3
    assert SCurve(100, 10, 2, 1).case == 4


def test_equals_ruckig_minimum_duration():
    L, V, A, J = random_cases(3000, seed=1)
    ours = scurve_duration(L, V, A, J)
    ref = np.array([ruckig_duration(*c) for c in zip(L, V, A, J, strict=True)])
    np.testing.assert_allclose(ours, ref, rtol=1e-9)
    cases = {SCurve(*c).case for c in zip(L, V, A, J, strict=True)}
    assert cases == {1, 2, 3, 4}


def test_broadcasting():
    d = scurve_duration(np.array([[1.0], [2.0]]), np.array([1.0, 2.0, 3.0]), 10.0, 100.0)
    assert d.shape == (2, 3)
    assert isinstance(scurve_duration(1.0, 1.0, 1.0, 1.0), float)


@pytest.mark.parametrize("bad", ["max_velocity", "max_acceleration", "max_jerk"])
def test_invalid_limits(bad):
    kw = dict(max_velocity=1.0, max_acceleration=1.0, max_jerk=1.0)
    kw[bad] = 0.0
    with pytest.raises(ValueError, match=f"{bad} must be > 0"):
        scurve_duration(1.0, **kw)
    with pytest.raises(ValueError, match=f"{bad} must be > 0"):
        SCurve(1.0, **kw)


def test_profile_reaches_distance_within_limits():
    for L, V, A, J in zip(*random_cases(200, seed=2), strict=True):
        for sign in (1, -1):
            c = SCurve(sign * L, V, A, J)
            # every segment sampled, however short it is
            edges = np.concatenate([[0.0], np.cumsum(c.durations)])
            t = np.unique(
                np.concatenate([np.linspace(a, b, 300) for a, b in itertools.pairwise(edges)])
            )
            p, v, a, j = c.evaluate(t)
            assert p[0] == 0 and p[-1] == sign * L and v[-1] == 0 and a[-1] == 0
            assert np.all(np.abs(v) <= V * (1 + 1e-9))
            assert np.all(np.abs(a) <= A * (1 + 1e-9))
            assert np.all(np.abs(j) <= J * (1 + 1e-9))
            # velocity integrates to the distance (trapezoid on a fine grid)
            assert (0.5 * (v[1:] + v[:-1]) * np.diff(t)).sum() == pytest.approx(sign * L, rel=1e-6)
            # continuity of position, velocity, acceleration at the segment boundaries
            dt = 1e-9 * c.durations[c.durations > 0].min()
            for tb in np.cumsum(c.durations)[:-1]:
                lo = c.evaluate([tb - dt])
                hi = c.evaluate([tb])
                for k, rate in ((0, V), (1, A), (2, J)):
                    assert abs(lo[k][0] - hi[k][0]) <= 2 * rate * dt + 1e-12 * abs(L)


def test_peak_values_reach_limits_when_case_says_so():
    c = SCurve(100, 10, 2, 1)  # case 4
    assert c.peak_velocity == pytest.approx(10) and c.peak_acceleration == pytest.approx(2)


def test_multi_axis_synchronised_duration_is_slowest_axis():
    L = np.array([10.0, 5.0, 1.0, 30.0, 90.0])
    V = np.array([50, 60, 30, 500, 1000.0])
    A = np.array([500, 600, 200, 10000, 30000.0])
    J = np.array([5000, 7000, 10000, 50000, 500000.0])
    ours = max(scurve_time(*c) for c in zip(L, V, A, J, strict=True))
    assert ours == pytest.approx(ruckig_duration(L, V, A, J, dofs=5), rel=1e-9)


def test_reduced_velocity_synchronises():
    for T_extra in (0.0, 0.1, 1.0, 10.0):
        T = scurve_time(2.0, 5.0, 20.0, 100.0) + T_extra
        v = reduced_velocity(2.0, T, 5.0, 20.0, 100.0)
        assert v <= 5.0
        assert scurve_time(2.0, v, 20.0, 100.0) == pytest.approx(T, rel=1e-12)
