"""The traction and braking zones of a lap and their numbers: the one definition.

Every command that names a zone uses :func:`number_zones`: ``lap``'s ``zones.csv``
(:attr:`hybridlap.LapResult.zones`), the plans ``zones:``, ``shares:``, ``lto:`` and
``longest:`` (:func:`hybridlap.kers.plan.traction_zones`), the LTO's zone table,
``zones.csv`` and ``plan.txt``, ``study zones`` and the figures' labels. The same
stretch of track therefore has the same number everywhere.

The rules:

- A **braking zone** is a run of braking segments; a **traction zone** a run of the
  others (full or part throttle, and the coasting of a gear shift).
- On a flying lap a zone that runs over the start line is **one** zone (its
  ``end_index`` is smaller than its ``start_index``): the straight cut by the line is
  one straight.
- Zones are numbered from 1 in lap order, traction and braking zones each on their
  own, starting with the zone the lap starts in: on a flying lap traction zone 1 is
  the straight through the start line when the line is on one.
- A traction run shorter than :data:`MIN_ZONE_LENGTH` that is not *real* is an
  artefact and belongs to the braking zone around it (with its neighbours it becomes
  one braking zone). A traction run is real when the engine is at full throttle in
  at least one of its segments: the driver accelerates there, so KERS power can buy
  speed. The artefacts are the few segments inside a corner complex where the speed
  follows the cornering limit at part throttle between two braking runs (on the 25
  racing lines of the racetrack database at a 2 m step: 2-16 m long, gaining at most
  1.5 m/s). Braking runs are never merged: any braking, however short, puts the car
  back on the braking envelope, which is what separates two traction zones.

Only numpy and pandas here, so that every layer can import it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

MIN_ZONE_LENGTH = 20.0
"""Shortest traction zone that is not real [m] (see the module): a traction run
shorter than this at part throttle throughout is merged into the braking zone around
it. 20 m is at most 0.5 s at the 40-60 m/s of the corner complexes where such runs
occur, at most 30 kJ at the 2009 rules' 60 kW (under 8 % of the lap's 400 kJ), and the
part-throttle runs under 20 m on the 25 racing lines gain at most 1.5 m/s: the speed
follows the cornering limit there, so KERS power cannot buy any."""

ZONE_TABLE_COLUMNS = ["zone", "kind", "start_index", "end_index", "start_distance",
                      "end_distance", "length", "entry_speed", "exit_speed"]
"""Columns of :func:`number_zones`' table."""


def _runs(braking: np.ndarray, periodic: bool) -> list[list]:
    """Maximal runs ``[start, count, is_braking]`` in lap order; on a periodic lap a run
    over the line is one run, first, starting before the line."""
    n = braking.shape[0]
    change = np.flatnonzero(braking[1:] != braking[:-1]) + 1
    starts = np.concatenate(([0], change))
    ends = np.concatenate((change, [n]))
    runs = [[int(s), int(e - s), bool(braking[s])] for s, e in zip(starts, ends)]
    if periodic and len(runs) > 1 and runs[0][2] == runs[-1][2]:
        last = runs.pop()
        runs[0] = [last[0], last[1] + runs[0][1], last[2]]
    return runs


def _length(distance: np.ndarray, start: int, count: int) -> float:
    """Length of ``count`` segments from ``start``, over the line if need be [m]."""
    n = distance.shape[0] - 1
    end = start + count
    if end <= n:
        return float(distance[end] - distance[start])
    return float(distance[n] - distance[start] + distance[end - n] - distance[0])


def _is_artefact(run: list, distance: np.ndarray, full_throttle: np.ndarray) -> bool:
    start, count, is_braking = run
    if is_braking or _length(distance, start, count) >= MIN_ZONE_LENGTH:
        return False
    n = full_throttle.shape[0]
    idx = (start + np.arange(count)) % n
    return not bool(full_throttle[idx].any())


def _merge_artefacts(runs: list[list], distance: np.ndarray, full_throttle: np.ndarray,
                     periodic: bool) -> list[list]:
    """Merge each artefact traction run with the braking runs beside it into one braking
    run (the circular order of the runs is kept; a lap keeps at least one traction run)."""
    while sum(not r[2] for r in runs) > 1:
        k = next((k for k, r in enumerate(runs) if _is_artefact(r, distance, full_throttle)),
                 None)
        if k is None:
            break
        if periodic:
            # kinds alternate round a flying lap: k has a braking run on each side
            first = (k - 1) % len(runs)
            runs = runs[first:] + runs[:first]
            lo, hi = 0, 2
        else:
            lo, hi = max(k - 1, 0), min(k + 1, len(runs) - 1)
        merged = [runs[lo][0], sum(r[1] for r in runs[lo:hi + 1]), True]
        runs = runs[:lo] + [merged] + runs[hi + 1:]
    return runs


def _from_the_line(runs: list[list], n: int) -> list[list]:
    """The runs rotated to start with the one that holds segment 0."""
    for k, (s, c, _) in enumerate(runs):
        if s == 0 or s + c > n:
            return runs[k:] + runs[:k]
    return runs


def number_zones(braking: np.ndarray, full_throttle: np.ndarray, distance: np.ndarray,
                 speed: np.ndarray, periodic: bool) -> pd.DataFrame:
    """The zones of a lap, numbered (see the module for the rules).

    Parameters
    ----------
    braking : ndarray of bool, shape (N,)
        Segments the car brakes in.
    full_throttle : ndarray of bool, shape (N,)
        Segments the engine gives its full force in.
    distance : ndarray, shape (N+1,)
        Lap distance of the nodes [m].
    speed : ndarray, shape (N+1,)
        Speed at the nodes [m/s].
    periodic : bool
        A flying lap (a zone may run over the line) rather than a standing one.

    Returns
    -------
    DataFrame
        One row per zone, in lap order from the line (:data:`ZONE_TABLE_COLUMNS`):
        ``zone`` (1-based, traction and braking each on their own), ``kind``
        ("traction"/"braking"), ``start_index``, ``end_index`` (exclusive; smaller than
        the start when the zone runs over the line), ``start_distance`` [m],
        ``end_distance`` [m], ``length`` [m], ``entry_speed`` [m/s], ``exit_speed`` [m/s].
    """
    braking = np.asarray(braking, dtype=bool)
    n = braking.shape[0]
    if n == 0:
        return pd.DataFrame(columns=ZONE_TABLE_COLUMNS)
    runs = _runs(braking, periodic)
    runs = _from_the_line(_merge_artefacts(runs, distance, np.asarray(full_throttle, bool),
                                           periodic), n)
    rows, counter = [], {"traction": 0, "braking": 0}
    for s, c, is_brake in runs:
        kind = "braking" if is_brake else "traction"
        counter[kind] += 1
        e = (s + c) % n if s + c != n else n
        rows.append({"zone": counter[kind], "kind": kind, "start_index": s, "end_index": e,
                     "start_distance": float(distance[s]), "end_distance": float(distance[e]),
                     "length": _length(distance, s, c), "entry_speed": float(speed[s]),
                     "exit_speed": float(speed[e])})
    return pd.DataFrame(rows, columns=ZONE_TABLE_COLUMNS)


def zone_segments(start: int, end: int, n: int) -> np.ndarray:
    """The segment indices of a zone from ``start`` to ``end`` (exclusive), over the line
    when ``end <= start`` (a whole-lap zone has ``start`` 0 and ``end`` n)."""
    if end > start:
        return np.arange(start, end)
    return np.concatenate((np.arange(start, n), np.arange(0, end)))


def zone_pieces(start: int, end: int, n: int) -> list[tuple[int, int]]:
    """A zone as one or two ``(start, end)`` index ranges in lap order of the zone: for
    a zone over the line the part before it, then the part after."""
    if end > start:
        return [(start, end)]
    return [(start, n)] + ([(0, end)] if end > 0 else [])
