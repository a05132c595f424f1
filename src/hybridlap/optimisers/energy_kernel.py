"""Kernels of the energy-management optimiser (numba, typed records, SI).

The lap is cut into *parts*: the traction zones, each run from its start to the apex
that ends the braking zone after it, where the car is back on the braking envelope
whatever it did before (the zone over the line is one part that goes on over the
line, or two parts, after and before the line: see :mod:`hybridlap.optimisers.energy`).
In each part the driver's policy is one of a family (:func:`part_candidates`):

- deploy from the part's start at as much power as allowed (the speed taper, the
  machine, the rules) until a budget of ``k`` energy units is spent, skipping the
  segments where the engine alone saturates the rear tyres;
- and then, from a chosen point to the end of the traction run, nothing more, or
  harvest while driving (super-clipping: the MGU-K takes the engine's unused
  force, then a cut of the drive), or lift and coast (throttle closed, the MGU-K
  harvesting) up to the braking point;
- braking always regenerates as much as allowed.

Each candidate's run gives its time, the change of stored energy, the lowest and
highest store energy on the way, and what it released and recovered against the
per-lap limits. :func:`allocate_energy` is then a dynamic programme over parts on a
state of (stored energy, released, recovered) on a grid of ``unit`` joules:

    T_{p+1}(x') = min over states x and candidates c of part p with x →c x'
                  of T_p(x) + t_c,

exact on its grid when the parts are decoupled (see :mod:`hybridlap.optimisers.energy`
for the check and the iteration where they are not).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..models import ALLOCATING, KERNEL
from ..solver.passes import forward_pass
from ..solver.records import KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST, KersState, PassStart, Reference

VARIANT_NONE = 0
"""Harvest variant: nothing after the deployment (braking regenerates)."""
VARIANT_CLIP = 1
"""Harvest variant: super-clip from the cut to the end of the traction run."""
VARIANT_LIFT = 2
"""Harvest variant: lift and coast from the cut to the braking point."""


class Parts(NamedTuple):
    """The parts :func:`part_candidates` runs (P each; int64 unless noted). A part over
    the line runs [start, end) up to the lap's end, then goes on from node
    ``follow_start`` (0) to ``follow_end`` with the speed and the store it reached."""

    starts: np.ndarray               # first segment of the traction run
    ends: np.ndarray                 # one past its last traction segment (braking point)
    stops: np.ndarray                # node where its run ends (the apex after it; -1: lap end)
    follow_starts: np.ndarray        # over the line: the run after it (0), else -1
    follow_ends: np.ndarray          # one past its last traction segment after the line
    follow_stops: np.ndarray         # node where that run ends
    start_speeds: np.ndarray         # float: speed at the start [m/s]


class Variants(NamedTuple):
    """The harvest variants of each part, (P, V) each."""

    kind: np.ndarray                 # int64 VARIANT_* (-1: none)
    cut: np.ndarray                  # int64 where the harvest starts, in segments from the
                                     # traction run's start (its length for none)


class Candidates(NamedTuple):
    """What :func:`part_candidates` fills, (P, V, K + 1) each [s, J, m, m/s]."""

    valid: np.ndarray                # int8: 1 where the run was made (0: a saturated repeat)
    time: np.ndarray                 # run time [s]
    store_change: np.ndarray         # stored energy at the end minus at the start [J]
    store_low: np.ndarray            # lowest stored energy on the way minus the start [J]
    store_high: np.ndarray           # highest [J]
    released: np.ndarray             # released, at the rule's point [J]
    recovered: np.ndarray            # recovered, at the rule's point [J]
    clip_m: np.ndarray               # distance super-clipped [m]
    lift_m: np.ndarray               # distance lifted and coasted [m]
    end_speed: np.ndarray            # speed at the run's end [m/s]
    line_store: np.ndarray           # over the line: the store change up to it [J]
    line_released: np.ndarray        # and the energy released up to it [J]


@njit(**KERNEL)
def traction_segment(parts, p, x):
    """Segment of position ``x`` along part ``p``'s traction run (over the line: its
    part before the line, then after it)."""
    first = parts.ends[p] - parts.starts[p]
    if x < first:
        return parts.starts[p] + x
    return parts.follow_starts[p] + x - first


@njit(**KERNEL)
def traction_length(parts, p):
    """Segments in part ``p``'s traction run."""
    length = parts.ends[p] - parts.starts[p]
    if parts.follow_starts[p] >= 0:
        length += parts.follow_ends[p] - parts.follow_starts[p]
    return length


@njit(**KERNEL)
def set_part_request(plan, parts, p, cut, kind, on):
    """Write (``on``) or clear the plan of part ``p``: deploy under budget 0 (before the
    line) or 1 (after it) up to position ``cut``, then the harvest variant ``kind``."""
    first = parts.ends[p] - parts.starts[p]
    for x in range(traction_length(parts, p)):
        i = traction_segment(parts, p, x)
        if not on:
            plan.request[i] = 0.0
            plan.budget_zone[i] = -1
            plan.lift_coast[i] = 0
        elif x < cut:
            plan.request[i] = math.inf
            plan.budget_zone[i] = 0 if x < first else 1
        elif kind == VARIANT_CLIP:
            plan.request[i] = -math.inf
        elif kind == VARIANT_LIFT:
            plan.lift_coast[i] = 1


@njit(**KERNEL)
def part_time(out, ds, i0, i1):
    """Time [s] over nodes i0 to i1 of the pass in ``out``."""
    t = 0.0
    for i in range(i0, i1):
        t += 2.0 * ds / (out.speed[i] + out.speed[i + 1])
    return t


@njit(**KERNEL)
def store_range(kout, i0, i1, e0, lo, hi):
    """The lowest and highest stored energy over nodes i0 to i1, relative to ``e0``,
    with the bounds so far ``lo``, ``hi`` [J]."""
    for i in range(i0, i1 + 1):
        d = kout.store_energy[i] - e0
        lo = min(lo, d)
        hi = max(hi, d)
    return lo, hi


@njit(**KERNEL)
def harvest_distances(kout, ds, i0, i1, clip, lift):
    """Distances super-clipped and lifted over segments i0 to i1, added to ``clip``,
    ``lift`` [m]."""
    for i in range(i0, i1):
        if kout.kers_mode[i] == KMODE_DRIVE_HARVEST:
            clip += ds
        elif kout.kers_mode[i] == KMODE_LIFT_COAST:
            lift += ds
    return clip, lift


@njit(**KERNEL)
def run_part(track, car, kers, plan, parts, p, e0, buffers, no_join, budget, c, v, k):
    """Part ``p``'s run with a deployment ``budget`` [J], booked into ``c`` at [p, v, k];
    returns what it released [J]."""
    env, out, kout, ref = buffers
    ds = track.segment_length
    n = track.normal_gravity.shape[0]
    plan.budget[0] = budget
    plan.budget[1] = 0.0
    start = PassStart(parts.starts[p], parts.start_speeds[p], parts.stops[p], no_join)
    last, st = forward_pass(track, car, kers, plan, start, KersState(e0, 0.0, 0.0), buffers)
    t = part_time(out, ds, parts.starts[p], last)
    lo, hi = store_range(kout, parts.starts[p], last, e0, 0.0, 0.0)
    clip, lift = harvest_distances(kout, ds, parts.starts[p], last, 0.0, 0.0)
    c.line_store[p, v, k] = st.energy - e0
    c.line_released[p, v, k] = st.released
    if parts.follow_starts[p] >= 0:
        # over the line: the same straight goes on from node 0 with what is left
        plan.budget[1] = budget - st.released
        fs = parts.follow_starts[p]
        start = PassStart(fs, out.speed[n], parts.follow_stops[p], no_join)
        last, st = forward_pass(track, car, kers, plan, start, st, buffers)
        t += part_time(out, ds, fs, last)
        lo, hi = store_range(kout, fs, last, e0, lo, hi)
        clip, lift = harvest_distances(kout, ds, fs, last, clip, lift)
    c.valid[p, v, k] = 1
    c.time[p, v, k] = t
    c.store_change[p, v, k] = st.energy - e0
    c.store_low[p, v, k] = lo
    c.store_high[p, v, k] = hi
    c.released[p, v, k] = st.released
    c.recovered[p, v, k] = st.recovered
    c.clip_m[p, v, k] = clip
    c.lift_m[p, v, k] = lift
    c.end_speed[p, v, k] = out.speed[last]
    return st.released


@njit(**ALLOCATING)
def part_candidates(track, car, kers, plan, energy0, scratch, parts, variants, unit, units_max,
                    todo, c):
    """Run every candidate of the parts ``todo``.

    Parameters
    ----------
    track, car, kers : TrackRecord, CarRecord, KersRecord
    plan : PlanRecord
        Scratch plan with two budgets and (N,) lift-and-coast flags (overwritten).
    energy0 : float
        Stored energy at each part's start [J] (the window should not bind).
    scratch : tuple
        (Envelope, LapBuffers, KersBuffers): the merged lap's envelope, and buffers.
    parts : Parts
    variants : Variants
    unit : float
        Deployment budget step [J, at the rule's release point].
    units_max : int
        Largest budget, in units.
    todo : ndarray of int64
        The parts to run.
    c : Candidates
        Filled at [p, :, :] for each part p of ``todo``.

    Returns
    -------
    int
        Number of runs.
    """
    env, out, kout = scratch
    buffers = (env, out, kout, Reference(out, np.full(out.speed.shape[0], -1, dtype=np.int64)))
    runs = 0
    nv = variants.kind.shape[1]
    no_join = np.empty(0, dtype=np.int8)
    for p in todo:
        for v in range(nv):
            kind, cut = variants.kind[p, v], variants.cut[p, v]
            c.valid[p, v, :] = 0
            if kind < 0:
                continue
            set_part_request(plan, parts, p, cut, kind, True)
            for k in range(units_max + 1):
                budget = k * unit
                released = run_part(track, car, kers, plan, parts, p, energy0, buffers,
                                    no_join, budget, c, v, k)
                runs += 1
                # once a larger budget releases no more, the rest repeat this run
                if (k > 0 and released < budget - 0.5 * unit) or cut == 0:
                    break
            set_part_request(plan, parts, p, cut, kind, False)
    return runs


@njit(**ALLOCATING)
def programme_forward(times, moves, limits, start):
    """The programme's forward sweep (see :func:`allocate_energy` for the arguments):
    the cost of every state after every part, (P + 1, S Q R), and, per part and state,
    the state before it and the candidate taken, (P, S Q R) each (-1: unreached)."""
    np_, nc = times.shape
    S, Q, R = limits[0], limits[1], limits[2]
    ns = S * Q * R
    cost = np.full((np_ + 1, ns), math.inf)
    came = np.full((np_, ns), -1, dtype=np.int64)
    pick = np.full((np_, ns), -1, dtype=np.int64)
    if not 0 <= start < S:
        return cost, came, pick
    cost[0, start * Q * R] = 0.0
    for p in range(np_):
        for x in range(ns):
            base = cost[p, x]
            if base == math.inf:
                continue
            s = x // (Q * R)
            q = (x // R) % Q
            r = x % R
            for ci in range(nc):
                t = times[p, ci]
                if t == math.inf:
                    continue
                dsu, lo, hi, qd, rd, drive = (moves[p, ci, 0], moves[p, ci, 1], moves[p, ci, 2],
                                              moves[p, ci, 3], moves[p, ci, 4], moves[p, ci, 5])
                if s + lo < 0:
                    continue
                q2 = q + qd if Q > 1 else 0
                if q2 > Q - 1:
                    continue
                s2 = s + dsu
                r2 = r + rd if R > 1 else 0
                if drive == 1:
                    if s + hi > S - 1 or s2 > S - 1 or r2 > R - 1:
                        continue
                else:
                    # braking harvest stops at a full store and at the recovery limit
                    over = s2 - (S - 1)
                    if over > 0:
                        s2 -= over
                        if R > 1:
                            r2 -= over
                    if R > 1 and r2 > R - 1:
                        s2 -= r2 - (R - 1)
                        r2 = R - 1
                    if s2 < 0:
                        continue
                y = (s2 * Q + q2) * R + r2
                val = base + t
                if val < cost[p + 1, y]:
                    cost[p + 1, y] = val
                    came[p, y] = x
                    pick[p, y] = ci
    return cost, came, pick


@njit(**ALLOCATING)
def end_costs(times, moves, limits, start, out):
    """The fastest time from store level ``start`` to each end level, into ``out`` (S,)
    (``inf`` where unreachable)."""
    cost, came, pick = programme_forward(times, moves, limits, start)
    QR = limits[1] * limits[2]
    out[:] = math.inf
    last = cost.shape[0] - 1
    for y in range(cost.shape[1]):
        level = y // QR
        if cost[last, y] < out[level]:
            out[level] = cost[last, y]


@njit(**ALLOCATING)
def allocate_energy(times, moves, limits, start, final, out_choice, at_least):
    """The fastest sequence of candidates over the parts, by dynamic programming.

    Parameters
    ----------
    times : ndarray, shape (P, C)
        Candidate run times [s] (``inf``: no candidate).
    moves : ndarray of int64, shape (P, C, 6)
        Per candidate, in grid units: store change, lowest and highest store on the
        way (relative), released, recovered, and 1 where it harvests while driving
        (0 where its only harvest is braking, which may be cut short by a full store
        or the recovery limit).
    limits : ndarray of int64, shape (3,)
        Grid sizes: store levels S, released levels Q, recovered levels R (1 where
        the rule has no such limit).
    start : int
        The store level at the start (released and recovered start at 0).
    final : int
        The store level required at the end, or -1 for any.
    at_least : bool
        ``final`` is the lowest level allowed at the end (else the only one).
    out_choice : ndarray of int64, shape (P, 2)
        Filled per part with the candidate chosen and the state index before it.

    Returns
    -------
    tuple
        (lap time [s] of the parts, the final state's flat index; ``inf`` and -1 where
        no sequence is feasible).
    """
    np_ = times.shape[0]
    QR = limits[1] * limits[2]
    cost, came, pick = programme_forward(times, moves, limits, start)
    ns = cost.shape[1]
    best = math.inf
    end = -1
    for y in range(ns):
        level = y // QR
        if final >= 0 and (level < final if at_least else level != final):
            continue
        if cost[np_, y] < best:
            best = cost[np_, y]
            end = y
    y = end
    for p in range(np_ - 1, -1, -1):
        if y < 0:
            out_choice[p, 0] = -1
            out_choice[p, 1] = -1
            continue
        out_choice[p, 0] = pick[p, y]
        out_choice[p, 1] = came[p, y]
        y = came[p, y]
    return best, end
