"""Plane geometry helpers for closed polylines.

The self-intersection test bins the segments of the loop into a uniform grid
of square cells no smaller than the longest segment, so that each segment
touches at most 2 x 2 cells, and tests only pairs that share a cell. This is
close to linear in the number of points for race tracks.
"""

from __future__ import annotations

import numpy as np

__all__ = ["closed_segments", "polyline_length", "find_self_crossings", "find_self_crossing",
           "count_crossings", "check_crossings"]


def closed_segments(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end points of the segments of a closed polyline.

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) vertex coordinates [m]; the loop closes from the last vertex back
        to the first (the first vertex must not be repeated).

    Returns
    -------
    start, end : numpy.ndarray
        (n, 2) segment start and end points [m]; segment ``i`` joins vertex
        ``i`` to vertex ``(i + 1) % n``.
    """
    start = np.column_stack([x, y]).astype(np.float64)
    return start, np.roll(start, -1, axis=0)


def polyline_length(x: np.ndarray, y: np.ndarray) -> float:
    """Length of a closed polyline [m].

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) vertex coordinates [m], first vertex not repeated.

    Returns
    -------
    float
        Sum of the segment lengths including the closing one [m].
    """
    start, end = closed_segments(x, y)
    return float(np.hypot(*(end - start).T).sum())


def _cell_pairs(start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """Candidate segment pairs ``(i, j)``, ``i < j``, that share a grid cell."""
    n = len(start)
    size = max(float(np.hypot(*(end - start).T).max()), 1e-9)
    lo = np.minimum(start, end)
    hi = np.maximum(start, end)
    origin = lo.min(axis=0)
    c_lo = np.floor((lo - origin) / size).astype(np.int64)
    c_hi = np.floor((hi - origin) / size).astype(np.int64)
    width = int(c_hi[:, 0].max()) + 2
    seg = np.arange(n)
    cells = []
    for dx in (0, 1):
        for dy in (0, 1):
            cx = np.minimum(c_lo[:, 0] + dx, c_hi[:, 0])
            cy = np.minimum(c_lo[:, 1] + dy, c_hi[:, 1])
            cells.append(cx + width * cy)
    entries = np.unique(np.column_stack([np.concatenate(cells), np.tile(seg, 4)]), axis=0)
    pairs = []
    for offset in range(1, len(entries)):
        same = entries[offset:, 0] == entries[:-offset, 0]
        if not same.any():
            break
        pairs.append(np.column_stack([entries[:-offset, 1][same], entries[offset:, 1][same]]))
    if not pairs:
        return np.empty((0, 2), dtype=np.int64)
    pairs = np.unique(np.sort(np.concatenate(pairs), axis=1), axis=0)
    gap = pairs[:, 1] - pairs[:, 0]
    return pairs[(gap != 1) & (gap != n - 1)]


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Sign of the turn a -> b -> c (> 0 counter-clockwise)."""
    cross = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return np.sign(cross)


def _intersects(p1: np.ndarray, p2: np.ndarray, q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Whether segments p1-p2 and q1-q2 touch or cross (vectorised)."""
    straddle_p = _orient(p1, p2, q1) * _orient(p1, p2, q2) <= 0
    straddle_q = _orient(q1, q2, p1) * _orient(q1, q2, p2) <= 0
    overlap = np.all((np.maximum(p1, p2) >= np.minimum(q1, q2))
                     & (np.maximum(q1, q2) >= np.minimum(p1, p2)), axis=1)
    return straddle_p & straddle_q & overlap


def find_self_crossings(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """All pairs of non-neighbouring segments of a closed polyline that touch.

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) vertex coordinates [m], n >= 3, first vertex not repeated.

    Returns
    -------
    numpy.ndarray
        (k, 2) integer pairs ``(i, j)``, ``i < j``, sorted, of segments that
        cross or touch (segment ``i`` joins vertex ``i`` to vertex ``i + 1``).
        Neighbouring segments, which share a vertex, are never reported.
    """
    start, end = closed_segments(np.asarray(x), np.asarray(y))
    pairs = _cell_pairs(start, end)
    if len(pairs) == 0:
        return pairs
    i, j = pairs[:, 0], pairs[:, 1]
    return pairs[_intersects(start[i], end[i], start[j], end[j])]


def count_crossings(pairs: np.ndarray, n: int, limit: int | None = None) -> int:
    """Number of distinct crossing places in the output of find_self_crossings.

    Pairs whose segments are both neighbours (a crossing through a shared
    vertex is reported up to four times) count as one place.

    Parameters
    ----------
    pairs : numpy.ndarray
        (k, 2) sorted segment pairs.
    n : int
        Number of segments of the loop.
    limit : int or None
        Stop counting once this many places are found.

    Returns
    -------
    int
        Number of separate crossing places.
    """
    def close(a: int, b: int) -> bool:
        return min(abs(a - b), n - abs(a - b)) <= 1

    places: list[tuple[int, int]] = []
    for i, j in pairs.tolist():
        near = any((close(i, a) and close(j, b)) or (close(i, b) and close(j, a)) for a, b in places)
        if not near:
            places.append((i, j))
            if limit is not None and len(places) >= limit:
                break
    return len(places)


def find_self_crossing(x: np.ndarray, y: np.ndarray) -> tuple[int, int] | None:
    """First pair of non-neighbouring segments of a closed polyline that touch.

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) vertex coordinates [m], n >= 3, first vertex not repeated.

    Returns
    -------
    tuple of int or None
        Indices ``(i, j)``, ``i < j``, of two crossing segments, or None for a
        simple loop.
    """
    pairs = find_self_crossings(x, y)
    return None if len(pairs) == 0 else (int(pairs[0, 0]), int(pairs[0, 1]))


def check_crossings(x: np.ndarray, y: np.ndarray, bridges: int) -> tuple[int, int] | None:
    """A crossing beyond the ``bridges`` allowed ones, or None if all is well.

    Parameters
    ----------
    x, y : numpy.ndarray
        (n,) vertex coordinates [m], first vertex not repeated.
    bridges : int
        Number of places where the circuit may pass over itself.

    Returns
    -------
    tuple of int or None
        A segment pair ``(i, j)`` to report when the number of crossing
        places differs from ``bridges``; ``(-1, -1)`` when there are fewer
        crossings than bridges; None when they match.
    """
    pairs = find_self_crossings(x, y)
    places = count_crossings(pairs, len(x), limit=bridges + 1)
    if places == bridges:
        return None
    if places < bridges:
        return (-1, -1)
    return int(pairs[0, 0]), int(pairs[0, 1])
