"""The layered choice of every hole's configuration along a fixed order: the brute-force
optimum over every combination, with holes of fewer candidates and a start."""

import itertools

import numpy as np
import pytest

from holeseq.sequencing import best_configurations


@pytest.mark.parametrize("seed", range(20))
def test_layered_choice_against_brute_force(seed):
    rng = np.random.default_rng(seed)
    n, K = int(rng.integers(1, 6)), int(rng.integers(1, 4))
    count = rng.integers(1, K + 1, n)
    start = rng.uniform(0, 3, K)
    step = rng.uniform(0, 3, (n - 1, K, K))
    best = min(
        start[c[0]] + sum(step[m, c[m], c[m + 1]] for m in range(n - 1))
        for c in itertools.product(*(range(k) for k in count))
    )
    r = best_configurations(start, step, count)
    assert r.cost == pytest.approx(best, abs=1e-12)
    assert np.all(r.choice < count)
    c = r.choice
    assert start[c[0]] + sum(step[m, c[m], c[m + 1]] for m in range(n - 1)) == pytest.approx(best)


def test_layered_choice_errors():
    with pytest.raises(ValueError, match=r"step_cost must be \(n - 1, 2, 2\), got shape \(3, 2\)"):
        best_configurations(np.zeros(2), np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"count must be \(n,\) = \(2,\) with values 1..2"):
        best_configurations(np.zeros(2), np.zeros((1, 2, 2)), [1, 3])
    with pytest.raises(ValueError, match="no choice of candidates has a finite cost"):
        best_configurations(np.zeros(2), np.full((1, 2, 2), np.inf))
