"""Kernels of the lap-time optimiser (numba, plain arrays, SI).

:func:`zone_time_curves` runs each traction zone on its own, from its start
on the merged lap to the apex that ends the braking zone after it, once for
every energy budget on a grid of ``unit`` joules; :func:`allocate` then
shares the lap's energy between the zones by dynamic programming over zones
(a knapsack):

    G_z(u) = max over e ≤ u of  G_{z−1}(u − e) + g_z(e),   G_0 = 0,

where g_z(e) is the time zone z saves with e units. The allocation is exact
when the zones are decoupled, i.e. when each zone starts on the braking
envelope at a speed that no deployment elsewhere changes; see
:mod:`hybridlap.optimisers.lto` for how the coupled case is handled.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..solver import layout as L
from ..solver.kernel import forward_pass, kers_lap_kernel


@njit(cache=True)
def _segment_time(ds, v, i0, i1):
    t = 0.0
    for i in range(i0, i1):
        t += 2.0 * ds / (v[i] + v[i + 1])
    return t


@njit(cache=True)
def zone_time_curves(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                     meq_tab, vb, vb_eval, kp, eff_tab, cap_tab, energy0, starts, ends, stops,
                     follow_starts, follow_ends, follow_stops, start_speeds, unit, units_max,
                     out_time, out_released, out_first):
    """Time of each zone's run against the energy budget it may deploy.

    Parameters
    ----------
    starts, ends : ndarray of int64, shape (Z,)
        First and one-past-last segment of each traction zone.
    stops : ndarray of int64, shape (Z,)
        Node where each zone's run ends: the apex after its braking zone, where
        the car is on the envelope whatever it deployed (the lap's end for the
        last zone).
    follow_starts, follow_ends, follow_stops : ndarray of int64, shape (Z,)
        For a zone cut by the start line (it runs to the lap's end): the part
        after the line, which its run continues into from node 0 with the
        speed and the budget left; -1 elsewhere.
    start_speeds : ndarray, shape (Z,)
        Speed at each zone's start [m/s].
    unit : float
        Energy grid step [J] (at the rule's release point).
    units_max : int
        Largest budget, in units.
    out_time : ndarray, shape (Z, units_max + 1)
        Filled: run time of zone z with budget u units [s].
    out_released : ndarray, shape (Z, units_max + 1)
        Filled: energy the run really released [J].
    out_first : ndarray, shape (Z, units_max + 1)
        Filled: of that, the energy released before the line [J].

    Returns
    -------
    int
        Number of zone runs.
    """
    n = road.shape[1]
    nz = starts.shape[0]
    v = np.empty(n + 1)
    gear = np.empty(n, dtype=np.int64)
    fx = np.empty(n)
    favail = np.empty(n)
    resist = np.empty(n)
    mode = np.empty(n, dtype=np.int8)
    clamped = np.empty(n + 1, dtype=np.int8)
    ev = np.empty(n)
    kf = np.zeros(n)
    store = np.empty(n + 1)
    e1 = np.zeros(n)
    e2 = np.zeros(n)
    e3 = np.zeros(n)
    e4 = np.zeros(n)
    extra = np.zeros(n)
    request = np.zeros(n)
    budget_zone = np.full(n, -1, dtype=np.int64)
    budget = np.zeros(1)
    state = np.zeros(L.N_STATE)
    no_join = np.empty(0, dtype=np.int8)
    runs = 0
    for z in range(nz):
        s, e, stop = starts[z], ends[z], stops[z]
        fs, fe, fstop = follow_starts[z], follow_ends[z], follow_stops[z]
        for i in range(s, e):
            request[i] = math.inf
            budget_zone[i] = 0
        if fs >= 0:
            for i in range(fs, fe):
                request[i] = math.inf
                budget_zone[i] = 0
        saturated = False
        for u in range(units_max + 1):
            if saturated:
                out_time[z, u] = out_time[z, u - 1]
                out_released[z, u] = out_released[z, u - 1]
                out_first[z, u] = out_first[z, u - 1]
                continue
            budget[0] = u * unit
            state[L.S_ENERGY] = energy0
            state[L.S_RELEASED] = 0.0
            state[L.S_RECOVERED] = 0.0
            last = forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab,
                                total_ratios, meq_tab, extra, vb, vb_eval, start_speeds[z],
                                no_join, s, stop, kp, eff_tab, cap_tab, request, budget_zone,
                                budget, state, v, gear, fx, favail, resist, mode, clamped, ev, kf,
                                store, e1, e2, e3, e4)
            runs += 1
            t = _segment_time(ds, v, s, last)
            first = state[L.S_RELEASED]
            if fs >= 0:
                # over the line: the same straight goes on from node 0 with what is left
                budget[0] = u * unit - first
                last2 = forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab,
                                     total_ratios, meq_tab, extra, vb, vb_eval, v[n], no_join,
                                     fs, fstop, kp, eff_tab, cap_tab, request, budget_zone,
                                     budget, state, v, gear, fx, favail, resist, mode, clamped,
                                     ev, kf, store, e1, e2, e3, e4)
                runs += 1
                t += _segment_time(ds, v, fs, last2)
            out_time[z, u] = t
            out_released[z, u] = state[L.S_RELEASED]
            out_first[z, u] = first
            # once a larger budget no longer releases more, the zone is saturated
            if u > 0 and state[L.S_RELEASED] < (u - 0.5) * unit:
                saturated = True
        for i in range(s, e):
            request[i] = 0.0
            budget_zone[i] = -1
        if fs >= 0:
            for i in range(fs, fe):
                request[i] = 0.0
                budget_zone[i] = -1
    return runs


@njit(cache=True)
def allocate(gain, units_total, out_units):
    """Share ``units_total`` energy units between zones to save the most time.

    Parameters
    ----------
    gain : ndarray, shape (Z, U + 1)
        Time saved by zone z with u units [s] (non-decreasing is not assumed).
    units_total : int
        Units available over the lap.
    out_units : ndarray of int64, shape (Z,)
        Filled with the optimal units per zone.

    Returns
    -------
    float
        The largest total time saved [s].
    """
    nz = gain.shape[0]
    umax = gain.shape[1] - 1
    best = np.zeros((nz + 1, units_total + 1))
    choice = np.zeros((nz, units_total + 1), dtype=np.int64)
    for z in range(nz):
        for u in range(units_total + 1):
            b = -math.inf
            c = 0
            top = u if u < umax else umax
            for e in range(top + 1):
                val = best[z, u - e] + gain[z, e]
                if val > b:
                    b = val
                    c = e
            best[z + 1, u] = b
            choice[z, u] = c
    u = units_total
    for z in range(nz - 1, -1, -1):
        out_units[z] = choice[z, u]
        u -= choice[z, u]
    return best[nz, units_total]


@njit(cache=True)
def kers_lap_time(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios, meq_tab,
                  vb, vb_eval, v_start, kp, eff_tab, cap_tab, request, budget_zone, budget,
                  energy0, work):
    """Lap time [s] of a KERS lap (the fifth pass, flying), with preallocated scratch.

    ``work`` is a tuple of scratch arrays from :func:`kers_lap_scratch`.
    """
    (v, gear, fx, favail, resist, mode, clamped, ev, kf, store, e1, e2, e3, e4, extra,
     state) = work
    state[:] = 0.0
    state[L.S_ENERGY] = energy0
    n = road.shape[1]
    kers_lap_kernel(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                    meq_tab, extra, vb, vb_eval, v_start, True, kp, eff_tab, cap_tab, request,
                    budget_zone, budget, state, v, gear, fx, favail, resist, mode, clamped, ev,
                    kf, store, e1, e2, e3, e4)
    return _segment_time(ds, v, 0, n)


def kers_lap_scratch(n: int) -> tuple:
    """Scratch arrays for :func:`kers_lap_time` on a lap of ``n`` segments."""
    return (np.empty(n + 1), np.empty(n, dtype=np.int64), np.empty(n), np.empty(n), np.empty(n),
            np.empty(n, dtype=np.int8), np.empty(n + 1, dtype=np.int8), np.empty(n),
            np.zeros(n), np.empty(n + 1), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n),
            np.zeros(n), np.zeros(L.N_STATE))
