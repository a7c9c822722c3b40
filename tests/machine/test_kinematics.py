import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from holeseq import Machine, direction_to_angles, tool_direction
from holeseq.machine.kinematics import machine_to_workpiece, workpiece_to_machine

ZERO = dict(dx=0.0, dy=0.0, dz=0.0, df=0.0, dc=0.0)
OFFS = dict(dx=1.0, dy=2.0, dz=3.0, df=4.0, dc=5.0)


def test_identity_at_zero_angles():
    q = workpiece_to_machine([10.0, -20.0, 5.0, 0.0, 0.0], ZERO)
    np.testing.assert_allclose(q, [10.0, -20.0, 5.0, 0.0, 0.0], atol=1e-12)


def test_b90_by_hand():
    # b = 90: R = [[0, 0, -1], [0, 1, 0], [1, 0, 0]] -> X = -(z + dc) + dx, Y = y + dy,
    # Z = x + dz - df
    q = workpiece_to_machine([10.0, 20.0, 5.0, 90.0, 0.0], OFFS)
    np.testing.assert_allclose(q, [-(5 + 5) + 1, 20 + 2, 10 + 3 - 4, 90.0, 0.0], atol=1e-12)


def test_c90_by_hand():
    # c = 90, b = 0: R = [[0, 1, 0], [-1, 0, 0], [0, 0, 1]] -> X = y, Y = -x, Z = z + dc
    q = workpiece_to_machine([10.0, 20.0, 5.0, 0.0, 90.0], OFFS)
    np.testing.assert_allclose(q, [20 + 1, -10 + 2, 5 + 5 + 3 - 4, 0.0, 90.0], atol=1e-12)


def test_general_by_hand():
    # b = 30, c = 45: cB = sqrt(3)/2, sB = 1/2, cC = sC = sqrt(2)/2; z + dc = 10
    cb, sb, cc, sc = math.sqrt(3) / 2, 0.5, math.sqrt(2) / 2, math.sqrt(2) / 2
    x, y, zz = 10.0, 20.0, 10.0
    expected = [
        cb * cc * x + cb * sc * y - sb * zz + 1.0,
        -sc * x + cc * y + 2.0,
        sb * cc * x + sb * sc * y + cb * zz + 3.0 - 4.0,
    ]
    q = workpiece_to_machine([x, y, 5.0, 30.0, 45.0], OFFS)
    np.testing.assert_allclose(q[:3], expected, rtol=1e-14)
    assert q[0] == pytest.approx(0.6123724356957945 * 30 - 4.0)
    assert q[1] == pytest.approx(7.0710678118654755 + 2.0)
    # and the compiled path kernels' joint end points (the same form, compiled)
    from holeseq.motion.paths import make_path

    m = replace(Machine.default(), offsets=OFFS)
    jp = make_path(m, np.array([x, y, 5.0, 30.0, 45.0]), np.zeros(5), "joint")
    np.testing.assert_allclose(jp.params[1:4], expected, rtol=1e-14)


def test_inverse_is_eq_3_7():
    q = np.array([14.0, 9.0, 18.0, 30.0, 45.0])
    p = machine_to_workpiece(q, OFFS)
    np.testing.assert_allclose(workpiece_to_machine(p, OFFS), q, atol=1e-12)
    # eq. (3.7) by hand: [x, y, z] = R^T ([X, Y, Z] - [dx, dy, dz - df]) - [0, 0, dc]
    b, c = np.radians(30.0), np.radians(45.0)
    R = np.array([[np.cos(b) * np.cos(c), np.cos(b) * np.sin(c), -np.sin(b)],
                  [-np.sin(c), np.cos(c), 0.0],
                  [np.sin(b) * np.cos(c), np.sin(b) * np.sin(c), np.cos(b)]])  # fmt: skip
    want = R.T @ (q[:3] - [1.0, 2.0, 3.0 - 4.0]) - [0.0, 0.0, 5.0]
    np.testing.assert_allclose(p[:3], want, atol=1e-12)


finite = st.floats(-500, 500, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.tuples(finite, finite, finite, st.floats(-120, 120), st.floats(-720, 720)),
             min_size=1, max_size=20),
    st.tuples(*[st.floats(-200, 200)] * 5),
)  # fmt: skip
def test_round_trip(poses, offs):
    offsets = dict(zip(("dx", "dy", "dz", "df", "dc"), offs, strict=True))
    p = np.array(poses)
    back = machine_to_workpiece(workpiece_to_machine(p, offsets), offsets)
    np.testing.assert_allclose(back, p, rtol=0, atol=1e-9)


def test_machine_methods_vectorised():
    m = Machine.default()
    rng = np.random.default_rng(1)
    p = rng.uniform(-100, 100, (1000, 5))
    q = m.to_machine(p)
    assert q.shape == (1000, 5)
    np.testing.assert_allclose(m.to_workpiece(q), p, atol=1e-9)


def test_tool_direction_eq_4_5():
    np.testing.assert_allclose(tool_direction(0, 0), [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(tool_direction(90, 90), [0, 1, 0], atol=1e-15)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(tool_direction(45, 0), [s, 0, s], atol=1e-15)


def test_direction_to_angles_basic():
    assert direction_to_angles([1, 0, 1]) == pytest.approx((45.0, 0.0))
    b, c = direction_to_angles([0, -1, 0])
    np.testing.assert_allclose(tool_direction(b, c), [0, -1, 0], atol=1e-12)


def test_direction_pole_keeps_previous_c():
    assert direction_to_angles([0, 0, 2], previous_c=37.5) == (0.0, 37.5)
    assert direction_to_angles([0, 0, 1]) == (0.0, 0.0)


def test_direction_picks_solution_inside_b_travel():
    b, c = direction_to_angles([1, 0, 1], b_range=(-120, 30))
    assert b == pytest.approx(-45.0)
    assert c % 360 == pytest.approx(180.0)
    np.testing.assert_allclose(tool_direction(b, c), np.array([1, 0, 1]) / math.sqrt(2), atol=1e-12)


def test_direction_unwraps_c_near_previous():
    _b, c = direction_to_angles([1, 0.01, 1], previous_c=350.0)
    assert c == pytest.approx(360.0 + math.degrees(math.atan2(0.01, 1)), abs=1e-9)


def test_direction_errors():
    with pytest.raises(ValueError, match="zero length"):
        direction_to_angles([0, 0, 0])
    with pytest.raises(ValueError, match=r"outside the B travel \[-10, 10\]"):
        direction_to_angles([1, 0, 0.2], b_range=(-10, 10))
