import math

import numpy as np
from numba import njit

from holeseq.motion.trig import sincos


@njit(cache=True)
def _many(x, out):
    for k in range(x.size):
        out[0, k], out[1, k] = sincos(x[k])


def _ulps(got, want):
    """Error in ulps of the value; where the value is nearly 0 (at multiples of pi/2, where
    the two-part reduction's own error of ~1e-25 is many of its ulps), in ulps of 1e-8."""
    return np.abs(got - want) / np.spacing(np.maximum(np.abs(want), 1e-8))


def test_sincos_within_one_ulp_of_the_c_library():
    """Every quadrant, both signs, the multiples of pi/4 and their neighbours, and the
    rotary angles of several turns: within 1 ulp of the C library (numpy's sin and cos)."""
    rng = np.random.default_rng(7)
    k = np.arange(-40, 41)
    edges = np.concatenate([k * math.pi / 2, k * math.pi / 4, np.nextafter(k * math.pi / 4, 9e9)])
    x = np.concatenate([rng.uniform(-20, 20, 200_000), rng.uniform(-700, 700, 20_000),
                        rng.normal(0, 1e-3, 2000), edges, [0.0, -0.0, 1e-300]])  # fmt: skip
    out = np.empty((2, x.size))
    _many(x, out)
    assert _ulps(out[0], np.sin(x)).max() <= 1.0
    assert _ulps(out[1], np.cos(x)).max() <= 1.0


def test_sincos_is_math_at_every_quadrant():
    """The quadrants' signs and swaps, point by point against `math` (scalar calls)."""
    for q in range(-8, 8):
        for r in (0.1, 0.7):
            x = q * math.pi / 2 + r
            s, c = sincos(x)
            assert abs(s - math.sin(x)) <= 2e-16 and abs(c - math.cos(x)) <= 2e-16
