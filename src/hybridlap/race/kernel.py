"""Compiled core of the race: plain arrays in, plain arrays out (numba).

The tables of :class:`hybridlap.race.model.RaceModel` enter as node arrays
(fuel [kg] and the quantity, linear between nodes):

``fly``      (fuel, lap time [s], lap fuel [kg], KERS released [J])
``stand``    (fuel, extra time [s], extra fuel [kg]) of the standing first lap
``p_in``     (fuel, Δin [s]);  ``p_out`` (fuel, Δout [s])
``limits``   (tank [kg], minimum fuel [kg], refuel rate [kg/s], tyre change
             [s], stop allowance [s])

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
def fuel_before(after, first, fly_x, fly_f, st_x, st_f, tank):
    """Fuel [kg] at the start of a lap that leaves ``after`` [kg] at its end
    (fixed point of f = after + burn(f)); ``first``: the standing lap."""
    f = after
    for _ in range(60):
        g = f if f < tank else tank
        if g < 0.0:
            g = 0.0
        burn = _at(g, fly_x, fly_f)
        if first:
            burn += _at(g, st_x, st_f)
        new = after + burn
        if abs(new - f) <= 1e-12:
            return new
        f = new
    return f


@njit(cache=True)
def _back_one_lap(prev, first, fly_x, fly_f, st_x, st_f, tank, out):
    """``out[r]`` = fuel before a lap that ends with ``prev[r - 1]`` (``inf`` once
    that is beyond the tank), for r = 1..; ``prev`` may be ``out`` itself."""
    for r in range(1, out.shape[0]):
        p = prev[r - 1]
        out[r] = np.inf if p > tank else fuel_before(p, first, fly_x, fly_f, st_x, st_f, tank)


@njit(cache=True)
def stint_fuels(max_laps, end_fuel, first, fly_x, fly_f, st_x, st_f, tank, out):
    """``out[r]``: fuel [kg] at the start of a stint of ``r`` laps that ends at
    ``end_fuel`` [kg] (``inf`` once beyond the tank); ``first`` when its first
    lap is the standing lap. ``out`` has ``max_laps + 1`` entries."""
    out[0] = end_fuel
    if not first:
        _back_one_lap(out, False, fly_x, fly_f, st_x, st_f, tank, out)
        return
    flying = np.empty(max_laps + 1)
    flying[0] = end_fuel
    _back_one_lap(flying, False, fly_x, fly_f, st_x, st_f, tank, flying)
    _back_one_lap(flying, True, fly_x, fly_f, st_x, st_f, tank, out)


@njit(cache=True)
def race_kernel(n_laps, stop_laps, loads, tyre, fly_x, fly_t, fly_f, fly_k, st_x, st_t, st_f,
                in_x, in_l, out_x, out_l, limits, out):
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
        burn = _at(f, fly_x, fly_f)
        t_st = 0.0
        if lap == 1:
            t_st = _at(f, st_x, st_t)
            burn += _at(f, st_x, st_f)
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
        row[C_KERS] = _at(f, fly_x, fly_k)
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
