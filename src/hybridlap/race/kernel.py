"""Compiled core of the race: plain arrays in, plain arrays out (numba).

The tables of :class:`hybridlap.race.model.RaceModel` enter as node arrays
(fuel [kg] and the quantity, linear between nodes):

``fly``      (fuel, lap time [s], lap fuel [kg], KERS released [J])
``stand``    (fuel, extra time [s], extra fuel [kg]) of the standing first lap
``p_in``     (fuel, Δin [s]);  ``p_out`` (fuel, Δout [s])
``limits``   (tank [kg], minimum fuel [kg], refuel rate [kg/s], tyre change
             [s], stop allowance [s])
``tr``       (time [s], fuel [kg], KERS released [J]), each (K, nodes of ``fly``):
             what lap j = 1..K of the race adds to the periodic flying lap, the
             store carried from the layout's initial state
             (:mod:`hybridlap.race.lap_table`; zeros without KERS)

Status codes of :func:`race_kernel`: 0 feasible; ``-lap`` when the fuel at
the end of that lap falls below the minimum; ``1000 + lap`` when the stop
after that lap overfills the tank; ``2000 + lap`` when that lap starts outside
0..tank.
"""

from __future__ import annotations

import numpy as np
from numba import njit

# columns of the lap-by-lap output of race_kernel
C_FUEL, C_TIME, C_FLY, C_STAND, C_TYRE, C_IN, C_STAT, C_OUT, C_BURN, C_ADDED, C_KERS = range(11)
N_COLUMNS = 11


@njit(cache=True)
def _at(x, xs, ys):
    return np.interp(x, xs, ys)


@njit(cache=True)
def stationary_time(added, limits):
    """Stationary time [s]: the longer of refuelling ``added`` [kg] and the tyre
    change, plus the allowance."""
    refuel = added / limits[2]
    return (refuel if refuel > limits[3] else limits[3]) + limits[4]


@njit(cache=True)
def lap_burn(g, lap, fly_x, fly_f, st_x, st_f, tr_f):
    """Fuel [kg] that lap ``lap`` (1-based) of the race burns from ``g`` [kg]: the
    periodic flying lap, lap 1's standing start and the first laps' transition."""
    burn = _at(g, fly_x, fly_f)
    if lap == 1:
        burn += _at(g, st_x, st_f)
    if lap <= tr_f.shape[0]:
        burn += _at(g, fly_x, tr_f[lap - 1])
    return burn


@njit(cache=True)
def fuel_before(after, lap, fly_x, fly_f, st_x, st_f, tr_f, tank):
    """Fuel [kg] at the start of lap ``lap`` (1-based) that leaves ``after`` [kg] at its
    end (fixed point of f = after + burn(f))."""
    f = after
    for _ in range(60):
        g = f if f < tank else tank
        if g < 0.0:
            g = 0.0
        new = after + lap_burn(g, lap, fly_x, fly_f, st_x, st_f, tr_f)
        if abs(new - f) <= 1e-12:
            return new
        f = new
    return f


@njit(cache=True)
def stint_fuels(max_laps, end_fuel, start_lap, fly_x, fly_f, st_x, st_f, tr_f, tank, out):
    """``out[r]``: fuel [kg] at the start of a stint of ``r`` laps whose first lap is lap
    ``start_lap`` (1-based: 1 is the standing lap) and that ends at ``end_fuel`` [kg]
    (``inf`` once beyond the tank). ``out`` has ``max_laps + 1`` entries."""
    n_tr = tr_f.shape[0]
    periodic = np.empty(max_laps + 1)   # a stint of q laps after the first n_tr
    periodic[0] = end_fuel
    for q in range(1, max_laps + 1):
        p = periodic[q - 1]
        periodic[q] = np.inf if p > tank else fuel_before(p, max(n_tr, 1) + 1, fly_x, fly_f,
                                                             st_x, st_f, tr_f, tank)
    out[0] = end_fuel
    for r in range(1, max_laps + 1):
        last = start_lap + r - 1
        tail = min(r, max(0, last - max(n_tr, 1 if start_lap == 1 else 0)))
        f = periodic[tail]
        for lap in range(last - tail, start_lap - 1, -1):
            f = np.inf if f > tank else fuel_before(f, lap, fly_x, fly_f, st_x, st_f, tr_f,
                                                    tank)
        out[r] = f


@njit(cache=True)
def race_kernel(n_laps, stop_laps, loads, tyre, fly_x, fly_t, fly_f, fly_k, st_x, st_t, st_f,
                in_x, in_l, out_x, out_l, limits, tr_t, tr_f, tr_k, out):
    """The race lap by lap (see :mod:`hybridlap.race.model`).

    ``stop_laps`` (int, increasing, 1-based) and ``loads`` (start fuel, then
    fuel added per stop) [kg]; ``tyre`` (stints, 3): offset [s], loss per lap
    [s] and per lap² [s] of each stint's compound (zeros for none). ``out``
    (n_laps, N_COLUMNS) receives the laps. Returns the status code.
    """
    tank, min_fuel = limits[0], limits[1]
    fuel = loads[0]
    stint = 0
    age = 0
    pending = 0.0
    k = 0
    for lap in range(1, n_laps + 1):
        if fuel < -1e-9 or fuel > tank + 1e-9:
            return 2000 + lap
        f = fuel if fuel < tank else tank
        if f < 0.0:
            f = 0.0
        t_fly = _at(f, fly_x, fly_t)
        kers = _at(f, fly_x, fly_k)
        if lap <= tr_t.shape[0]:
            t_fly += _at(f, fly_x, tr_t[lap - 1])
            kers += _at(f, fly_x, tr_k[lap - 1])
        burn = lap_burn(f, lap, fly_x, fly_f, st_x, st_f, tr_f)
        t_st = 0.0
        if lap == 1:
            t_st = _at(f, st_x, st_t)
        t_tyre = tyre[stint, 0] + tyre[stint, 1] * age + tyre[stint, 2] * age * age
        end = fuel - burn
        if end < min_fuel - 1e-9:
            return -lap
        t_in = 0.0
        t_stat = 0.0
        added = 0.0
        pit = k < stop_laps.shape[0] and stop_laps[k] == lap
        if pit:
            added = loads[k + 1]
            if end + added > tank + 1e-9:
                return 1000 + lap
            t_in = _at(f, in_x, in_l)
            t_stat = stationary_time(added, limits)
        row = out[lap - 1]
        row[C_FUEL] = fuel
        row[C_FLY] = t_fly
        row[C_STAND] = t_st
        row[C_TYRE] = t_tyre
        row[C_IN] = t_in
        row[C_STAT] = t_stat
        row[C_OUT] = pending
        row[C_TIME] = t_fly + t_st + t_tyre + t_in + t_stat + pending
        row[C_BURN] = burn
        row[C_ADDED] = added
        row[C_KERS] = kers
        pending = 0.0
        fuel = end + added
        age += 1
        if pit:
            g = fuel if fuel < tank else tank
            pending = _at(g, out_x, out_l)
            stint += 1
            age = 0
            k += 1
    return 0
