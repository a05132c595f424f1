"""Compiled exact strategy optimiser: dynamic programming over stints (numba).

A strategy is a sequence of stints. Each stint ends with the fuel
``e_r = min_fuel + r δ`` left in the tank (``r = 0`` is "just enough"; a
reserve grid of step ``δ`` lets the optimiser carry fuel from one stint to
the next, which can pay where a stop's stationary time is set by the tyre
change rather than by refuelling). With the end fuel fixed, the fuel at the
start of each lap of a stint depends only on the laps left in it, so a
stint's time and fuel depend only on its length, its end level and whether
the lap it starts on: lap 1 (the standing lap), one of the first laps of the
race (whose store has not settled yet, :mod:`hybridlap.race.lap_table`), or a
later one. With ``j`` that start (``j = min(lap, S) - 1``, S = the number of
starts told apart) let

* ``T[j, r, L]``: time of a stint of ``L`` laps starting on start ``j`` and
  ending at ``e_r`` [s], ``inf`` where its fuel does not fit (``T1`` = ``T[0]``);
* ``F[j, r, L]``: the fuel that stint needs at its start [kg];
* ``D[c, L]``: tyre loss over ``L`` laps on compound ``c`` [s] (``inf`` past
  its life);
* ``In[j, r]``: Δin of the in-lap ending a stint at ``e_r`` when the in-lap is
  on start ``j``; ``Out[j, r, L]``: Δout of the out-lap starting a stint
  (``j``, ``r``, ``L``) [s];
* the stationary time of a stop that adds ``F[r', L] - e_r`` (never
  negative: fuel cannot be taken out).

The value ``V[k, n, r, m]`` is the least time to finish lap ``n`` at the end
of a stint left with ``e_r``, after ``k`` stops, with the compounds of the
set ``m`` used:

    V[0, L, r, {c}]         = T[0, r, L] + D[c, L]
    V[k+1, n+L, r', m|{c}]  = min over (n, r, m, c) of V[k, n, r, m] + In[j(n), r]
                              + stationary(F[j', r', L] - e_r) + Out[j', r', L]
                              + T[j', r', L] + D[c, L],   j' = j(n + 1)

and the best race with ``K`` stops is ``min over m of V[K, N, 0, m]``
(finishing with more than the minimum is never better). Every length, end
level, count and compound is enumerated: it is exact over the strategies of
the grid, with O(K N² R² C 2^C) work.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..race.kernel import stationary_time


@njit(cache=True)
def stint_dp(n_laps, max_stops, end_fuel, times, start_fuel, tyre, loss_in, loss_out, limits,
             out_value, out_parent):
    """Fill ``out_value[k, n, r, m]`` (see the module) and ``out_parent[k, n, r, m]`` =
    (previous lap, previous end level, previous set, compound).

    ``end_fuel`` (R,) is e_r [kg]; ``times``, ``start_fuel`` and ``loss_out`` are
    (S, R, N+1) and ``loss_in`` (S, R), row j for a stint (or an in-lap) on lap j + 1
    of the race, the last row for every later lap; ``tyre`` (C, N+1) is D (one row of
    zeros without a tyre model); ``limits`` as in :mod:`hybridlap.race.kernel`.
    """
    n_r = end_fuel.shape[0]
    n_c = tyre.shape[0]
    n_m = out_value.shape[3]
    n_s = times.shape[0]
    out_value[:] = np.inf
    out_parent[:] = -1
    for r in range(n_r):
        for c in range(n_c):
            m = 1 << c
            for L in range(1, n_laps + 1):
                v = times[0, r, L] + tyre[c, L]
                if v < out_value[0, L, r, m]:
                    out_value[0, L, r, m] = v
                    out_parent[0, L, r, m, 0] = 0
                    out_parent[0, L, r, m, 1] = 0
                    out_parent[0, L, r, m, 2] = 0
                    out_parent[0, L, r, m, 3] = c
    for k in range(max_stops):
        for n in range(1, n_laps):
            j_in = (n if n < n_s else n_s) - 1
            j = n if n < n_s else n_s - 1         # the next stint starts on lap n + 1
            for r in range(n_r):
                into = loss_in[j_in, r]
                for m in range(n_m):
                    base = out_value[k, n, r, m]
                    if not np.isfinite(base):
                        continue
                    base += into
                    for L in range(1, n_laps - n + 1):
                        for r2 in range(n_r):
                            added = start_fuel[j, r2, L] - end_fuel[r]
                            if added < -1e-9 or not np.isfinite(times[j, r2, L]):
                                continue
                            part = (base + stationary_time(added if added > 0.0 else 0.0,
                                                           limits)
                                    + loss_out[j, r2, L] + times[j, r2, L])
                            for c in range(n_c):
                                v = part + tyre[c, L]
                                m2 = m | (1 << c)
                                if v < out_value[k + 1, n + L, r2, m2]:
                                    out_value[k + 1, n + L, r2, m2] = v
                                    out_parent[k + 1, n + L, r2, m2, 0] = n
                                    out_parent[k + 1, n + L, r2, m2, 1] = r
                                    out_parent[k + 1, n + L, r2, m2, 2] = m
                                    out_parent[k + 1, n + L, r2, m2, 3] = c
