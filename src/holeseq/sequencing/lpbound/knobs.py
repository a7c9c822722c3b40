"""The LP bound's knobs, each with why it has its value."""

from __future__ import annotations

import numpy as np

EPS = 1e-6  # LP values within this of 0 or 1 count as 0 or 1
MAX_NODES = 6000  # N x N booleans (36 MB at 6000) mark the LP's edges
BRANCH_NODES = 400  # branch and bound only below this
THRESHOLDS = (EPS, 0.1, 0.3)  # blossom handles: components of the edges above these
MIN_CUT_NODES = 600  # Stoer–Wagner only on shrunk support graphs up to this size
MAX_TEETH = 128  # blossoms with more teeth are left out (their rows would be (k, N) wide)
COMB_LEVELS = 0.5 ** np.arange(1, 9)  # comb search levels, see `_comb_cuts`
