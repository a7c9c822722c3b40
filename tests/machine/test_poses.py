"""Where a job's holes are (`holeseq.machine.poses`): where the control chooses the rotary
positions (a tool vector), the order decides them, and the first is nearest the approach."""

import numpy as np
import pytest

from holeseq import Machine, nc
from holeseq.machine import approach_pose, control_chosen, follow_control, hole_poses

from ..helpers import vector_dome

M = Machine.default()


def test_the_order_decides_where_the_control_puts_a_vector():
    """The same vectors in another order: the program read back has other rotary positions
    than the first program's (so timing the rewrite at the program's would be wrong), and
    they are what `hole_poses(order=)` and `follow_control` say."""
    job = nc.parse(vector_dome(30, 7), "v.mpf")
    P = hole_poses(job, M)
    order = np.arange(30)[::-1]
    again = nc.parse(nc.format(job, order), "o.mpf")
    Q = hole_poses(again, M)  # in the new order
    assert np.allclose(Q, hole_poses(job, M, order)[order], atol=1e-9)
    assert np.allclose(Q, follow_control(M, P, control_chosen(job), order,
                                         approach_pose(job, M)[0][3:])[order], atol=1e-9)  # fmt: skip
    assert np.abs(Q[:, 3:] - P[order, 3:]).max() > 1.0


def test_the_first_vector_is_placed_nearest_the_approach():
    d = np.array([0.3, 0.2, np.sqrt(1 - 0.13)])
    sols = M.rotary_for_direction(d)
    assert len(sols) == 2
    for b, c in sols:
        text = (f"TRAORI\nG0 X0 Y0 Z60 B{b:.6f} C{c:.6f}\n"
                f"G0 X1 Y2 Z3 A3={d[0]} B3={d[1]} C3={d[2]}\nM64\nM30\n")  # fmt: skip
        got = hole_poses(nc.parse(text, "v.mpf"), M)[0, 3:]
        assert got == pytest.approx((b, c), abs=1e-6)
