import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq import make_path, tool_direction
from holeseq.motion.paths import PATH_KINDS

from ..helpers import M_OFF, kind_machines, machine, machine_moves, random_chain_machines

KINDS = list(PATH_KINDS)


def random_pair(rng, same_sign=True):
    p0 = np.r_[rng.uniform(-100, 100, 3), rng.uniform(5, 80), rng.uniform(-180, 180)]
    p1 = np.r_[rng.uniform(-100, 100, 3), rng.uniform(5, 80), rng.uniform(-180, 180)]
    if not same_sign:
        p1[3] *= -1
    return p0, p1


def wrap(a):
    return (a + 180.0) % 360.0 - 180.0


@pytest.mark.parametrize("kind", KINDS)
def test_end_points_are_the_holes(kind):
    rng = np.random.default_rng(3)
    for _ in range(200):
        p0, p1 = random_pair(rng, same_sign=rng.random() < 0.7)
        path = make_path(M_OFF, p0, p1, kind)
        q0, q1 = M_OFF.to_machine(p0), M_OFF.to_machine(p1)
        np.testing.assert_allclose(path.q0, q0, atol=1e-9)
        d = path.q1 - q1
        d[4] = wrap(d[4])
        np.testing.assert_allclose(d, 0, atol=1e-9)


@pytest.mark.parametrize("kind", KINDS)
def test_analytic_derivatives_match_finite_differences(kind):
    rng = np.random.default_rng(4)
    h = 1e-5
    u = np.linspace(0.02, 0.98, 9)
    for _ in range(150):
        p0, p1 = random_pair(rng, same_sign=rng.random() < 0.7)
        path = make_path(M_OFF, p0, p1, kind)
        d = path.evaluate(u)
        dp, dm = path.evaluate(u + h), path.evaluate(u - h)
        for k in range(3):
            fd = (dp[k] - dm[k]) / (2 * h)
            scale = 1 + np.abs(d[k + 1]).max()
            assert np.abs(fd - d[k + 1]).max() <= 1e-5 * scale


def test_tcp_tool_tip_straight_and_vector_on_great_circle():
    rng = np.random.default_rng(5)
    u = np.linspace(0, 1, 21)
    for _ in range(100):
        p0, p1 = random_pair(rng)
        path = make_path(M_OFF, p0, p1, "tcp-great-circle")
        if path.fallback:
            continue
        wp = path.workpiece(u)
        np.testing.assert_allclose(wp[:, :3], p0[:3] + np.outer(u, p1[:3] - p0[:3]), atol=1e-9)
        # the tool tip in machine coordinates is eq. (3.8) of the workpiece pose
        np.testing.assert_allclose(path.evaluate(u)[0], M_OFF.to_machine(wp), atol=1e-9)
        v0, v1 = tool_direction(p0[3], p0[4]), tool_direction(p1[3], p1[4])
        v = tool_direction(wp[:, 3], wp[:, 4])
        theta = math.acos(np.clip(v0 @ v1, -1, 1))
        # on the plane of v0, v1, at an angle growing linearly with u
        n = np.cross(v0, v1)
        np.testing.assert_allclose(v @ n, 0, atol=1e-9)
        np.testing.assert_allclose(np.arccos(np.clip(v @ v0, -1, 1)), theta * u, atol=1e-7)


def test_axes_linear_interpolates_angles():
    p0 = np.array([0, 0, 0, 10.0, 170.0])
    p1 = np.array([10, 5, 1, 30.0, -170.0])
    path = make_path(M_OFF, p0, p1, "tcp-axes-linear")
    wp = path.workpiece([0, 0.5, 1])
    np.testing.assert_allclose(wp[:, 3], [10, 20, 30])
    np.testing.assert_allclose(wp[:, 4], [170, 180, 190])  # modulo C: the short way


def test_joint_path_is_linear_in_machine_axes():
    p0, p1 = np.array([0, 0, 0, 10.0, 170.0]), np.array([10, 5, 1, 30.0, -170.0])
    path = make_path(M_OFF, p0, p1, "joint")
    _q, d1, d2, d3 = path.evaluate(np.linspace(0, 1, 5))
    assert np.all(d2 == 0) and np.all(d3 == 0)
    assert d1[0, 4] == pytest.approx(20.0)


def test_limited_c_axis_goes_the_programmed_way():
    m = machine(c_modulo=False)
    path = make_path(m, [0, 0, 0, 10, 170], [0, 0, 0, 30, -170], "joint")
    assert path.evaluate([0.0])[1][0, 4] == pytest.approx(-340.0)


def test_no_orientation_change_is_finite():
    path = make_path(M_OFF, [0, 0, 0, 20, 30], [10, 0, 0, 20, 30])
    assert path.fallback is None
    _q, d1, _d2, d3 = path.evaluate(np.linspace(0, 1, 11))
    assert np.all(np.isfinite(d3))
    np.testing.assert_array_equal(d1[:, 3:], 0)


@pytest.mark.parametrize(
    ("p0", "p1", "reason"),
    [
        ([0, 0, 0, 20, 0], [5, 0, 0, -20, 0], "pole"),  # through the pole
        ([0, 0, 0, 0, 0], [5, 0, 0, 30, 90], "pole"),  # starts on the pole
        ([0, 0, 0, 60, 0], [5, 0, 0, 120, 180], "180 deg"),  # a half turn of the tool
        ([0, 0, 0, 30, 0], [5, 0, 0, -40, 90], "other rotary solution"),
        ([0, 0, 0, 0, 0], [5, 0, 0, 0, 90], "same tool vector"),
    ],
)
def test_awkward_cases_are_finite(p0, p1, reason):
    path = make_path(M_OFF, p0, p1)
    q, d1, d2, d3 = path.evaluate(np.linspace(0, 1, 101))
    for a in (q, d1, d2, d3):
        assert np.all(np.isfinite(a))
    if reason != "180 deg":
        assert reason in path.fallback
    d = path.q1 - M_OFF.to_machine(p1)
    d[4] = wrap(d[4])
    np.testing.assert_allclose(d, 0, atol=1e-9)


def test_near_pole_c_turns_fast():
    # the great circle passes at 1 deg from the pole: C must turn nearly 180 deg quickly
    path = make_path(M_OFF, [0, 0, 0, 20, -87], [0, 0, 0, 20, 93 - 5.8])
    assert path.fallback is None
    d1 = path.evaluate(np.linspace(0, 1, 2001))[1]
    assert np.abs(d1[:, 4]).max() > 1000  # deg per unit u
    assert np.all(np.isfinite(d1))


def test_unknown_path():
    with pytest.raises(ValueError, match="unknown path 'spline'"):
        make_path(M_OFF, [0] * 5, [1] * 5, "spline")


@settings(max_examples=100, deadline=None)
@given(
    st.lists(st.floats(-100, 100), min_size=3, max_size=3),
    st.floats(-110, 110),
    st.floats(-720, 720),
    st.lists(st.floats(-100, 100), min_size=3, max_size=3),
    st.floats(-110, 110),
    st.floats(-720, 720),
    st.sampled_from(KINDS),
)
def test_never_nan(xyz0, b0, c0, xyz1, b1, c1, kind):
    path = make_path(M_OFF, [*xyz0, b0, c0], [*xyz1, b1, c1], kind)
    for a in path.evaluate(np.linspace(0, 1, 33)):
        assert np.all(np.isfinite(a))


@pytest.mark.parametrize("example", ["machine.toml", "machine-head-head.toml",
                                     "machine-ac-trunnion.toml", "machine-head-table.toml"])  # fmt: skip
def test_velocity_alone_is_the_full_evaluations_first_derivative(example):
    """The velocity bounds evaluate q' alone (`path_eval` without ``higher``): the same bits
    as with the higher derivatives, on table, head and mixed machines and every path kind."""
    from pathlib import Path

    from holeseq import Machine
    from holeseq.motion.paths import path_eval

    m = Machine.from_toml(Path(__file__).parents[2] / "examples" / example)
    rng = np.random.default_rng(8)
    full, alone = np.empty((4, 5)), np.empty((4, 5))
    for _ in range(60):
        p0, p1 = random_pair(rng, same_sign=rng.random() < 0.7)
        for kind in KINDS:
            path = make_path(m, p0, p1, kind)
            for u in (0.0, 0.13, 0.5, 0.97):
                path_eval(path.params, u, full, False)
                alone[:] = np.nan
                path_eval(path.params, u, alone, False, False)
                assert np.array_equal(alone[:2], full[:2])
                if kind != "joint":  # (whose higher rows are 0, written either way)
                    assert np.isnan(alone[2:]).all()  # not computed


def _batched(P, us, higher=True):
    """`path_derivatives` at ``us`` (at most BATCH), as (3, n, 5)."""
    from holeseq.motion.paths import BATCH, W_D, W_U, path_derivatives, workspace

    w = workspace()
    w[:] = np.nan  # nothing left from before counts
    n = len(us)
    w[W_U * BATCH : W_U * BATCH + n] = us
    path_derivatives(P, w, n, higher)
    rows = w[W_D * BATCH : (W_D + 15) * BATCH].reshape(3, 5, BATCH)[:, :, :n]
    return rows.transpose(0, 2, 1)


def test_batched_derivatives_are_path_evals_to_the_last_bit():
    """`path_derivatives` (the vectorised loops s2/s3 evaluate paths with) gives the three
    derivatives bit for bit as `path_eval`, and q' alone (s2, the path bound) as well: every
    kind of machine, random chains, every path kind, the awkward cases (the pole, the other
    solution, the same vector), partial batches."""
    from holeseq.motion.paths import BATCH, path_eval

    machines = list(kind_machines().values()) + random_chain_machines(6, seed=11)
    q = np.empty((4, 5))
    awkward = [([0, 0, 0, 20, 0], [5, 0, 0, -20, 0]), ([0, 0, 0, 0, 0], [5, 0, 0, 30, 90]),
               ([0, 0, 0, 30, 0], [5, 0, 0, -40, 90]), ([0, 0, 0, 20, 30], [10, 0, 0, 20, 30])]  # fmt: skip
    checked = 0
    for i, m in enumerate(machines):
        moves = list(machine_moves(m, 12, seed=i)) + (awkward if i == 0 else [])
        for p0, p1 in moves:
            for kind in KINDS:
                P = make_path(m, np.asarray(p0, float), np.asarray(p1, float), kind).params
                for n in (BATCH, 7):
                    us = np.sort(np.random.default_rng(n + i).random(n))
                    us[0] = 0.0
                    got = _batched(P, us)
                    first = _batched(P, us, higher=False)[0]
                    for k, u in enumerate(us):
                        path_eval(P, u, q, False, True)
                        assert np.array_equal(got[:, k], q[1:], equal_nan=True), (m.name, kind, u)
                        path_eval(P, u, q, False, False)
                        assert np.array_equal(first[k], q[1], equal_nan=True), (m.name, kind, u)
                checked += 1
    assert checked > 500
