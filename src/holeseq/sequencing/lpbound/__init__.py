"""Cutting-plane lower bound: the subtour LP strengthened by blossom and comb inequalities.

The closed symmetric form of the problem (an open path through the dummy node ``d = n``,
whose edges cost 0) is relaxed to the linear programme

    min  sum c_e x_e   s.t.  x(delta(v)) = 2 for every node,
                             x(E(S)) <= |S| - 1 for the subtour sets S found so far,
                             x(E(H)) + sum_i x(E(T_i)) <= |H| + sum_i (|T_i| - 1) - (k + 1) / 2
                             for the combs found (handle H, an odd number k of pairwise
                             disjoint teeth T_i, each meeting H and its outside; blossoms are
                             the combs with two-node teeth),
                             lo_e <= x_e <= hi_e,

solved by HiGHS' dual simplex on a sparse edge set that grows by pricing. The bound it
returns does not rely on the LP's own optimality or on the edge set: for the row duals
``y`` (degree rows) and ``z <= 0`` (cut rows) of the last solve,

    L = 2 sum y + sum z_k r_k + sum_e min(rc_e lo_e, rc_e hi_e),   rc_e = c_e - (A^T (y, z))_e,

summed over *every* edge of the complete graph, is below every tour's cost (weak duality of
the Lagrangian relaxation with 0 <= x <= 1), whatever the LP solver did. The Held–Karp value is
the subtour LP's optimum; blossoms and combs close part of the rest (pr76: 2.81 % below the
optimum -> 0.9 %; fl1400, holes on grids in far-apart clusters: 1.71 % -> 1.2 % in 3 s, its
combs' teeth being whole clusters), and below `BRANCH_NODES` nodes HiGHS branch and bound on
the edges that reduced-cost fixing leaves closes more (pr76: 0.4 % in 3 s).

One concern a module: `knobs`, `graph` (support-graph kernels), `model` (the LP and its
pricing), `separation` (the inequalities), `bound` (rounds, branching, the entry points).
"""

from __future__ import annotations

from holeseq.sequencing.lpbound.bound import lp_bound, solve_lp, warm_up
from holeseq.sequencing.lpbound.knobs import MAX_NODES

__all__ = ["MAX_NODES", "lp_bound", "solve_lp", "warm_up"]
