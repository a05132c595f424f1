"""Compiled core of the Monte Carlo race: many draws of a race, every strategy in each.

Plain arrays in, plain arrays out (numba). The tables and ``limits`` are those of
:mod:`hybridlap.race.kernel`; one draw (sample) ``s`` is:

``phase[s, lap - 1]``      0 green, 1 safety car (SC), 2 virtual safety car (VSC)
``noise[s, lap - 1]``      lap-time noise of a green lap [s]
``pit_noise[s, j]``        added to the standstill of the car's j-th stop [s]
``fail_lap[s]``            lap of a failure (0: none): no strategy finishes

Every strategy ``k`` races the same draw (common random numbers). Strategy
arrays (``M`` = most stops of any strategy, padded):

``stop_laps[k, :n_stops[k]]``   planned stop laps (1-based, increasing)
``start_fuel[k, j]``            fuel at the start of stint j in the green race [kg]:
                                a planned stop fills up to it
``need[k, j, r]``               fuel a stint j of r laps needs at its start to end as
                                the green race's stint j ends [kg] (a stop moved
                                early under an SC fills up to it)
``tyre[k, j]``                  (offset [s], per lap [s], per lap² [s]) of stint j's
                                compound; ``life[k, j]`` its life in laps

``params``: SC lap time [s], VSC lap time [s], SC fuel factor, VSC fuel factor,
SC pit-loss factor, VSC pit-loss factor, reaction window K [laps] (0: none), react
to a VSC too (0/1), SC bunching (0/1), bunching gap [s].

A lap of strategy k (see :mod:`hybridlap.race.model` for the green race):
green, ``t = fly(f) + stand(f) + tr(f) + tyre(age) + noise`` (``stand`` on lap 1, ``tr``
on the first laps, as in :func:`hybridlap.race.kernel.race_kernel`); under SC/VSC
``t = max(fly + stand + tyre, t_sc/vsc)`` and the lap burns the fuel factor
times its green fuel. A stop adds the in-lap loss times the lap's pit-loss
factor and the standstill (the longer of refuelling and the tyre change, plus
the allowance, plus the draw), and the next lap the out-lap loss times that
lap's factor. When an SC ends, with bunching, the strategies close up behind
the leader to at most ``gap`` per place. Outputs per (draw, strategy): race
time [s] (``inf``: did not finish, or ran dry), stops made, stops moved under
an SC.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernel import _at, lap_burn, stationary_time

P_T_SC, P_T_VSC, P_FUEL_SC, P_FUEL_VSC, P_PIT_SC, P_PIT_VSC, P_REACT, P_REACT_VSC, \
    P_BUNCH, P_GAP = range(10)
N_PARAMS = 10


@njit(cache=True)
def _factor(phase, sc, vsc):
    if phase == 1:
        return sc
    if phase == 2:
        return vsc
    return 1.0


@njit(cache=True)
def mc_races(n_laps, phase, noise, pit_noise, fail_lap, stop_laps, n_stops, start_fuel, need,
             tyre, life, fly_x, fly_t, fly_f, st_x, st_t, st_f, in_x, in_l, out_x, out_l,
             limits, tr_t, tr_f, tr_k, params, out_time, out_stops, out_moved):
    """Race every strategy over every draw (see the module); fills ``out_time``
    (S, K) [s], ``out_stops`` and ``out_moved`` (S, K)."""
    n_samples = phase.shape[0]
    n_k = stop_laps.shape[0]
    tank, min_fuel = limits[0], limits[1]
    t_sc, t_vsc = params[P_T_SC], params[P_T_VSC]
    react = int(params[P_REACT])
    react_vsc = params[P_REACT_VSC] > 0.5
    bunch = params[P_BUNCH] > 0.5
    gap = params[P_GAP]
    fuel = np.empty(n_k)
    cum = np.empty(n_k)
    pending = np.empty(n_k)
    nxt = np.empty(n_k, dtype=np.int64)
    age = np.empty(n_k, dtype=np.int64)
    made = np.empty(n_k, dtype=np.int64)
    moved = np.empty(n_k, dtype=np.int64)
    last_react = np.empty(n_k, dtype=np.int64)
    ok = np.empty(n_k, dtype=np.bool_)
    for s in range(n_samples):
        if fail_lap[s] > 0:
            for k in range(n_k):
                out_time[s, k] = np.inf
                out_stops[s, k] = 0
                out_moved[s, k] = 0
            continue
        for k in range(n_k):
            fuel[k] = start_fuel[k, 0]
            cum[k] = 0.0
            pending[k] = 0.0
            nxt[k] = 0
            age[k] = 0
            made[k] = 0
            moved[k] = 0
            last_react[k] = -1
            ok[k] = True
        phase_id = 0
        for lap in range(1, n_laps + 1):
            ph = phase[s, lap - 1]
            if ph != 0 and (lap == 1 or phase[s, lap - 2] != ph):
                phase_id += 1
            fuel_factor = _factor(ph, params[P_FUEL_SC], params[P_FUEL_VSC])
            pit_factor = _factor(ph, params[P_PIT_SC], params[P_PIT_VSC])
            for k in range(n_k):
                if not ok[k]:
                    continue
                f = fuel[k]
                if f < -1e-9 or f > tank + 1e-9:
                    ok[k] = False
                    continue
                if f > tank:
                    f = tank
                if f < 0.0:
                    f = 0.0
                stint = made[k]
                a = age[k]
                green = _at(f, fly_x, fly_t) + tyre[k, stint, 0] + tyre[k, stint, 1] * a \
                    + tyre[k, stint, 2] * a * a
                burn = lap_burn(f, lap, fly_x, fly_f, st_x, st_f, tr_f)
                if lap == 1:
                    green += _at(f, st_x, st_t)
                if lap <= tr_t.shape[0]:
                    green += _at(f, fly_x, tr_t[lap - 1])
                if ph == 0:
                    t = green + noise[s, lap - 1]
                else:
                    floor = t_sc if ph == 1 else t_vsc
                    t = green if green > floor else floor
                burn *= fuel_factor
                t += pending[k] * pit_factor
                end = fuel[k] - burn
                if end < min_fuel - 1e-9:
                    ok[k] = False
                    continue
                j = nxt[k]
                planned = j < n_stops[k] and stop_laps[k, j] == lap
                early = False
                fill = 0.0
                if (not planned and react > 0 and j < n_stops[k] and a >= 1
                        and (ph == 1 or (react_vsc and ph == 2))
                        and last_react[k] != phase_id
                        and stop_laps[k, j] > lap and stop_laps[k, j] - lap <= react):
                    bound = stop_laps[k, j + 1] if j + 1 < n_stops[k] else n_laps
                    r = bound - lap
                    fill = need[k, j + 1, r]
                    if fill <= tank + 1e-9 and r <= life[k, j + 1]:
                        early = True
                if planned or early:
                    target = start_fuel[k, j + 1] if planned else fill
                    added = target - end
                    if added < 0.0:
                        added = 0.0
                    t += _at(f, in_x, in_l) * pit_factor
                    stat = stationary_time(added, limits) + pit_noise[s, made[k]]
                    t += stat if stat > 0.0 else 0.0
                    new = end + added
                    g = new if new < tank else tank
                    pending[k] = _at(g, out_x, out_l)
                    made[k] += 1
                    nxt[k] = j + 1
                    age[k] = 0
                    if early:
                        moved[k] += 1
                        last_react[k] = phase_id
                    fuel[k] = new
                else:
                    pending[k] = 0.0
                    age[k] = a + 1
                    fuel[k] = end
                cum[k] += t
            if bunch and ph == 1 and (lap == n_laps or phase[s, lap] != 1):
                _bunch(cum, ok, gap)
        for k in range(n_k):
            out_time[s, k] = cum[k] if ok[k] else np.inf
            out_stops[s, k] = made[k]
            out_moved[s, k] = moved[k]


@njit(cache=True)
def _bunch(cum, ok, gap):
    """Close the running strategies up behind the leader: the i-th in race-time order
    (i = 0 the leader) is at most ``i * gap`` [s] behind it."""
    n = cum.shape[0]
    order = np.argsort(cum)
    lead = 0.0
    place = -1
    for i in range(n):
        k = order[i]
        if not ok[k]:
            continue
        if place < 0:
            lead = cum[k]
            place = 0
        else:
            place += 1
            limit = lead + place * gap
            if cum[k] > limit:
                cum[k] = limit
