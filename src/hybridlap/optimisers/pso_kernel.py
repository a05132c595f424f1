"""Compiled exact strategy optimiser: dynamic programming over stints (numba).

With every stint ending at the minimum fuel (the car carries no fuel it will
not burn: more fuel is never faster, see :mod:`hybridlap.optimisers.pso`),
the fuel at the start of each lap of a stint depends only on the laps left
in it, so a stint's time, its fuel and the cost of the stop before it depend
only on its length, its compound and whether it is the first. Let

* ``T1[L]``, ``T[L]``: time of a first (standing) and of a later stint of
  ``L`` laps [s], ``inf`` where its fuel does not fit in the tank;
* ``D[c, L]``: tyre loss over ``L`` laps on compound ``c`` [s] (``inf`` past
  its life);
* ``P[L]``: cost of a stop followed by a stint of ``L`` laps: Δin of the
  in-lap + stationary time for the fuel added + Δout of the out-lap [s]
  (``P1`` when the stint before was a one-lap first stint, whose in-lap is the
  standing lap).

The value ``V[k, n, m]`` is the least time to finish lap ``n`` at the end of
a stint, with ``k`` stops made before it and the compounds of the set ``m``
used:

    V[0, L, {c}]        = T1[L] + D[c, L]
    V[k+1, n+L, m|{c}]  = min over (n, m, c) of V[k, n, m] + P[L] + T[L] + D[c, L]

and the best race with ``K`` stops is ``min_m V[K, N, m]`` over the allowed
sets. Every length, count and compound is enumerated, so it is exact over
the strategies it describes, with O(K N² C 2^C) work.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def stint_dp(n_laps, max_stops, t_first, t_later, tyre, p_stop, p_stop_after_one, out_value,
             out_parent):
    """Fill ``out_value[k, n, m]`` (see the module) and ``out_parent[k, n, m]`` =
    (previous lap, previous set, compound) for the reconstruction.

    ``tyre`` (C, N+1) is D (one row of zeros without a tyre model).
    """
    n_c = tyre.shape[0]
    n_m = out_value.shape[2]
    out_value[:] = np.inf
    out_parent[:] = -1
    for c in range(n_c):
        m = 1 << c
        for L in range(1, n_laps + 1):
            v = t_first[L] + tyre[c, L]
            if v < out_value[0, L, m]:
                out_value[0, L, m] = v
                out_parent[0, L, m, 0] = 0
                out_parent[0, L, m, 1] = 0
                out_parent[0, L, m, 2] = c
    for k in range(max_stops):
        for n in range(1, n_laps):
            for m in range(n_m):
                base = out_value[k, n, m]
                if not np.isfinite(base):
                    continue
                for L in range(1, n_laps - n + 1):
                    stop = p_stop_after_one[L] if (k == 0 and n == 1) else p_stop[L]
                    part = base + stop + t_later[L]
                    if not np.isfinite(part):
                        continue
                    for c in range(n_c):
                        v = part + tyre[c, L]
                        m2 = m | (1 << c)
                        if v < out_value[k + 1, n + L, m2]:
                            out_value[k + 1, n + L, m2] = v
                            out_parent[k + 1, n + L, m2, 0] = n
                            out_parent[k + 1, n + L, m2, 1] = m
                            out_parent[k + 1, n + L, m2, 2] = c
