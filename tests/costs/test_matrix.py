import numpy as np
import pytest

from holeseq import Machine, nc, travel_time
from holeseq.costs.matrix import (
    FULL_MATRIX_LIMIT,
    bound_matrix,
    cache_key,
    candidate_times,
    estimate_and_bound_matrices,
    pair_times,
    time_matrix,
)
from holeseq.fixtures.sample import PanelSpec, panel_program
from holeseq.machine import hole_poses

M = Machine.default()


@pytest.fixture(scope="module")
def poses():
    return hole_poses(nc.parse(panel_program(PanelSpec(holes=60, seed=2)), "p.mpf"), M)


@pytest.mark.parametrize("strategy", ["s1", "s2", "s3"])
def test_entries_are_travel_times(poses, strategy):
    T = time_matrix(M, poses, strategy, quiet=True)
    n = len(poses)
    assert T.shape == (n, n)
    assert np.all(np.diag(T) == 0) and np.array_equal(T, T.T)
    assert np.all(T[~np.eye(n, dtype=bool)] > 0)
    rng = np.random.default_rng(0)
    for i, j in rng.integers(0, n, (40, 2)):
        assert T[i, j] == pytest.approx(travel_time(M, poses[i], poses[j], strategy), rel=1e-9)
        assert T[i, j] == travel_time(M, poses[j], poses[i], strategy)  # bit for bit


def test_other_paths(poses):
    for path in ("joint", "tcp-axes-linear"):
        T = time_matrix(M, poses[:20], "s3", path, quiet=True)
        assert T[3, 7] == travel_time(M, poses[3], poses[7], "s3", path)


def test_lower_bound_holds(poses):
    T1 = time_matrix(M, poses, "s1", quiet=True)
    T3 = time_matrix(M, poses, "s3", quiet=True)
    assert np.all(T1 <= T3 * (1 + 1e-9))


@pytest.mark.parametrize("path", ["tcp-great-circle", "tcp-axes-linear", "joint"])
def test_estimate_and_bound_in_one_pass(poses, path):
    # the one-pass kernel shares the path build, nothing else: the same bits as apart
    E, B = estimate_and_bound_matrices(M, poses, path, quiet=True)
    assert np.array_equal(E, time_matrix(M, poses, "s2", path, quiet=True))
    assert np.array_equal(B, bound_matrix(M, poses, path, quiet=True))
    assert np.array_equal(E, E.T) and np.all(np.diag(B) == 0)


def test_pair_times_in_chunks(poses):
    # with progress (not quiet) the pairs go in chunks: the same values, in order
    rng = np.random.default_rng(1)
    i, j = rng.integers(0, len(poses), (2, 10_000))
    t = pair_times(M, poses, i, j, "s1", "joint", quiet=False)
    assert np.array_equal(t, pair_times(M, poses, i, j, "s1", "joint"))
    assert np.array_equal(t[-5:], pair_times(M, poses, i[-5:], j[-5:], "s1", "joint"))


def test_pair_times(poses):
    t = pair_times(M, poses, [0, 5, 9], [1, 2, 9])
    assert t[2] == 0.0
    assert t[0] == travel_time(M, poses[0], poses[1])


def test_disk_cache(poses, tmp_path):
    T = time_matrix(M, poses[:30], "s2", quiet=True, cache=tmp_path)
    files = list(tmp_path.glob("matrix-*.npy"))
    assert len(files) == 1
    # a second run loads the file: prove it by planting a marker in it
    marked = T.copy()
    marked[0, 1] = marked[1, 0] = 123.0
    np.save(files[0], marked)
    assert time_matrix(M, poses[:30], "s2", quiet=True, cache=tmp_path)[0, 1] == 123.0
    # another strategy, machine or part is another key
    other = M.with_limits(X={"max_jerk": 4000.0})
    assert cache_key(other, poses[:30], "s2", "tcp-great-circle") != cache_key(
        M, poses[:30], "s2", "tcp-great-circle"
    )
    time_matrix(other, poses[:30], "s2", quiet=True, cache=tmp_path)
    assert len(list(tmp_path.glob("matrix-*.npy"))) == 2
    assert not list(tmp_path.glob(".*tmp"))


def test_progress_callback(poses):
    seen = []
    time_matrix(M, poses[:20], "s1", quiet=True, progress=lambda d, t: seen.append((d, t)))
    assert seen[-1] == (190, 190)


@pytest.mark.parametrize("k", [1, 5, 12])
def test_candidates_are_the_exact_k_nearest(poses, k):
    T = time_matrix(M, poses, "s3", quiet=True)
    c = candidate_times(M, poses, k=k, quiet=True)
    Tm = T + np.diag(np.full(len(T), np.inf))
    np.testing.assert_array_equal(c.times, np.sort(Tm, axis=1)[:, :k])
    for i in range(len(poses)):
        np.testing.assert_array_equal(T[i, c.neighbors[i]], c.times[i])
    assert c.evaluated < len(poses) * (len(poses) - 1)  # pruning pruned


def test_candidates_best_first_near_the_pole():
    """On a panel whose tilt passes the pole, neighbouring holes can be a half turn of C
    apart (seconds away); the k-th time of the nearest holes alone would open a box of
    thousands. Best-first timing in rounds keeps the exact work near k per hole (the
    box-only search timed 86 per hole here), and the lists stay exact (sampled rows)."""
    p = hole_poses(nc.parse(panel_program(PanelSpec(holes=2000)), "p.mpf"), M)
    c = candidate_times(M, p, k=10, quiet=True)
    assert c.evaluated < 25 * len(p)
    for i in (0, 700, 1999):
        j = np.delete(np.arange(len(p)), i)
        t = pair_times(M, p, np.full(j.size, i), j, "s3")
        np.testing.assert_array_equal(c.times[i], np.sort(t)[:10])


def test_candidates_cached_evaluator(poses):
    c = candidate_times(M, poses, k=4, quiet=True)
    t = c.time(3, 40)
    assert t == travel_time(M, poses[3], poses[40]) == c.time(40, 3)
    assert c.time(7, 7) == 0.0
    many = c.times_of([1, 2, 3], [50, 51, 3])
    assert many[0] == travel_time(M, poses[1], poses[50]) and many[2] == 0.0


def test_candidates_oracle_times_any_pair(poses):
    """The oracle a compiled search carries times every pair as `travel_time` does, in the
    candidates' terms or another's, and re-sorts the lists in those terms."""
    c = candidate_times(M, poses, k=4, quiet=True)
    oracle, nb, nt = c.oracle()
    np.testing.assert_array_equal(nt, c.times)
    assert oracle.cost(3, 40) == travel_time(M, poses[3], poses[40]) and oracle.cost(5, 5) == 0.0
    np.testing.assert_array_equal(nb, c.neighbors)
    oracle2, nb2, nt2 = c.oracle("s1", "joint")
    assert oracle2.cost(3, 40) == travel_time(M, poses[3], poses[40], "s1", "joint")
    assert np.all(np.diff(nt2, axis=1) >= 0)  # nearest first again
    np.testing.assert_array_equal(nt2[0], [oracle2.cost(0, j) for j in nb2[0]])


def test_candidates_limited_c_axis(poses):
    data = __import__("tomllib").loads(M.to_toml())
    data["axes"]["C"].update(modulo=False, min=-360.0, max=360.0)
    m2 = Machine.from_dict(data)
    T = time_matrix(m2, poses[:30], "s3", quiet=True)
    c = candidate_times(m2, poses[:30], k=3, quiet=True)
    Tm = T + np.diag(np.full(30, np.inf))
    np.testing.assert_array_equal(c.times, np.sort(Tm, axis=1)[:, :3])


def test_bad_input(poses):
    with pytest.raises(ValueError, match=r"poses must have shape \(n, 5\)"):
        time_matrix(M, poses[:, :4])
    with pytest.raises(ValueError, match="unknown strategy 'fast'"):
        time_matrix(M, poses, "fast")
    big = np.zeros((FULL_MATRIX_LIMIT + 1, 5))
    with pytest.raises(ValueError, match="use candidate_times"):
        time_matrix(M, big)
