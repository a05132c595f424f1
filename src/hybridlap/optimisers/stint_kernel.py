"""Kernel of the stint DP (numba, plain arrays, SI).

Backward induction over the laps of a stint with the store energy as the
state (see :mod:`hybridlap.optimisers.stint` for the problem):

    V_N(j) = C(j),
    V_k(i) = min over j of  T_k(i, j) + V_{k+1}(j),     k = N-1, ..., 0,

where ``T_k(i, j)`` is the fastest time of lap k [s] from store level i to
level j (``inf``: infeasible) and ``C`` the cost of the end state (0 where the
stint may end, ``inf`` elsewhere).
"""

from __future__ import annotations

import math

from numba import njit

from ..models import KERNEL


@njit(**KERNEL)
def stint_backward(times, end_cost, value, choice):
    """Fill the value function and the best successor of every lap and level.

    Parameters
    ----------
    times : ndarray, shape (N, M, M)
        ``times[k, i, j]``: lap k from level i to level j [s]; ``inf`` infeasible.
    end_cost : ndarray, shape (M,)
        Cost of ending the stint at each level [s]: 0 allowed, ``inf`` not.
    value : ndarray, shape (N + 1, M)
        Filled: ``value[k, i]``, the least time from lap k at level i to the end [s].
    choice : ndarray of int64, shape (N, M)
        Filled: the level lap k should end at from level i (the first of equal
        minima; -1 where no finite path exists).
    """
    laps = times.shape[0]
    levels = times.shape[1]
    for j in range(levels):
        value[laps, j] = end_cost[j]
    for k in range(laps - 1, -1, -1):
        for i in range(levels):
            best = math.inf
            arg = -1
            for j in range(levels):
                v = times[k, i, j] + value[k + 1, j]
                if v < best:
                    best = v
                    arg = j
            value[k, i] = best
            choice[k, i] = arg


@njit(**KERNEL)
def stint_forward(choice, start, path):
    """Follow ``choice`` from level ``start``: ``path[k]`` is the level at the start
    of lap k, ``path[N]`` the end (``path`` of int64, shape (N + 1,))."""
    laps = choice.shape[0]
    path[0] = start
    for k in range(laps):
        path[k + 1] = choice[k, path[k]]
