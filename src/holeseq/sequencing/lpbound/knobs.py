"""The LP bound's knobs, each with why it has its value."""

from __future__ import annotations

import numpy as np

EPS = 1e-6  # LP values within this of 0 or 1 count as 0 or 1
MAX_NODES = 6000  # N x N booleans (36 MB at 6000) mark the LP's edges
# Each node's cheapest edges the LP starts from, and the solves a slack cut row survives, on
# LPs of `LEAN_NODES` nodes and more: there a smaller LP solves faster, pricing adds what it
# lacks and a cut found again costs less than one kept. 5 and 1 instead of 8 and 2 (2 cores,
# 3 s / 7 s): the bundled panel's joint bound 0.34 % -> 0.31 % from its order at 7 s, the
# 1200-hole ring 0.35 % -> 0.20 %; TSPLIB 1000-1900 nodes at 3 s within 1.19 % at worst
# (fl1400, was 1.39 %), 10 of 14 closer, 4 up to 0.02 % less. Smaller LPs keep 8 and 2: they
# are quick either way, and per round (a capped round count) 8 and 2 prove more (pr76 after
# 20 rounds: 1.45 % below the optimum with 5 and 1, under 1 % with 8 and 2)
LEAN_NODES = 1000
START_NEIGHBOURS = (8, 5)  # below / from LEAN_NODES
PURGE_ROUNDS = (2, 1)
# The cutting planes' end: a solve's bound misses the reduced costs of the edges it prices
# in (on the bundled panel, rounds 55-80: 0.001-0.05 s below the LP's value); solved again
# with them and no new rows (4 edges, 45 ms at round 61), the bound reaches that value
# (533.090 -> 533.112 s). That is done instead of a round once less time is left than
# END_GAME times the last round took (the round would most likely be cut short, proving
# nothing). Replayed on the panel's and the 1200-hole ring's first 100 rounds at LP time
# limits of 8-12 s: 1.0 raises the bound by 0.019 and 0.014 s on average, never lowers
# it; 1.25 by 0.024 and 0.016 s, but gives up rounds that would fit, which early in a
# bound (rounds that raise it more than pricing falls short) loses more than it gains.
# The panel at 10 s, 7 runs each alternated: 533.085-533.159 s against 533.090-533.157 s
# (below one run's spread). The small TSPLIB instances on a clock of their simplex
# iterations (`IterationClock` in the tests), 50 limits each: 1.0 never lower, 1.25 lower
# at 2 of ch150's.
# Nor does a round start with less time left than the last one's separation took (its cuts
# could not be solved): on vm1748 at 3 s the LP ended up to 0.17 s past its limit before,
# at most 0.02 s after.
END_GAME = 1.0
BRANCH_NODES = 400  # branch and bound only below this
THRESHOLDS = (EPS, 0.1, 0.3)  # blossom handles: components of the edges above these
MIN_CUT_NODES = 600  # Stoer–Wagner only on shrunk support graphs up to this size
MAX_TEETH = 128  # blossoms with more teeth are left out (their rows would be (k, N) wide)
COMB_LEVELS = 0.5 ** np.arange(1, 9)  # comb search levels, see `_comb_cuts`
