"""Sine and cosine in arithmetic that LLVM vectorises, for the paths' batched loops.

A call to the C library's ``sin`` or ``cos`` keeps a loop scalar: 15-16 ns a pair of calls
against 4.6-4.8 ns for `sincos` in a loop of 64 points (1 thread); with it the path
derivatives of the sample panel's moves take 38-45 ns a point instead of 52-62.

`sincos` is fdlibm's method: the argument reduced by the nearest multiple of pi/2 (Cody and
Waite, pi/2 in two parts, the first of 33 bits, so ``k * PIO2_1`` is exact for
``|k| < 2**20``), fdlibm's polynomials for sin and cos on [-pi/4, pi/4], the quadrant applied
by selects. Within 1 ulp of the C library's values (measured on 10^6 points in [-20, 20]
rad); the rotary angles it serves are a few turns at most. Beyond about 1.6e6 rad the
reduction loses accuracy.
"""

from __future__ import annotations

import math

from numba import njit

TWO_OVER_PI = 0.6366197723675814
PIO2_1 = 1.57079632673412561417e00  # pi/2, its first 33 bits
PIO2_1T = 6.07710050650619224932e-11  # pi/2 - PIO2_1
# fdlibm's __kernel_sin and __kernel_cos on [-pi/4, pi/4]
S1, S2, S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
S4, S5, S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
C1, C2, C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
C4, C5, C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit(cache=True)
def sincos(x):
    """``(sin x, cos x)`` of ``x`` [rad], branch-free (see the module's docstring)."""
    k = math.floor(x * TWO_OVER_PI + 0.5)
    r = (x - k * PIO2_1) - k * PIO2_1T
    z = r * r
    s = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))))
    hz = 0.5 * z
    w = 1.0 - hz  # 1 - z/2 with its rounding error added back (fdlibm)
    c = w + (((1.0 - w) - hz) + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))))
    q = int(k) & 3
    odd = (q & 1) == 1  # quadrants 1 and 3: sin and cos trade places
    sv = c if odd else s
    cv = s if odd else c
    sv = -sv if (q & 2) == 2 else sv
    cv = -cv if ((q + 1) & 2) == 2 else cv
    return sv, cv
