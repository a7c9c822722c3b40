import numpy as np
import pytest

from holeseq import Machine, time_matrix, travel_time
from holeseq.costs.retime import move_times, retime

M = Machine.default()


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(-40, 40, (n, 3)), rng.uniform(10, 50, n), rng.uniform(-90, 90, n)]
    )


def test_serial_and_parallel_agree_with_travel_time():
    p = _poses(80)
    order = np.random.default_rng(1).permutation(80)
    par = retime(M, p, order, "s4", workers=2, quiet=True)
    ser = retime(M, p, order, "s4", workers=1, quiet=True)
    assert par.shape == (79,)
    assert np.array_equal(par, ser)
    for k in (0, 40, 78):
        assert par[k] == travel_time(M, p[order[k]], p[order[k + 1]], "s4")


def test_kernel_strategies_use_the_pair_loop():
    p = _poses(6)
    t = move_times(M, p, [0, 1, 2], [3, 4, 5], "s3", "tcp-axes-linear")
    assert t[1] == pytest.approx(travel_time(M, p[1], p[4], "s3", "tcp-axes-linear"), rel=1e-12)
    assert retime(M, p, [2]).shape == (0,)


def test_s4_matrix_refused():
    with pytest.raises(ValueError, match="strategy 's4' is not for matrices"):
        time_matrix(M, _poses(3), "s4")
    with pytest.raises(ValueError, match="unknown strategy 's9'"):
        move_times(M, _poses(3), [0], [1], "s9")
