"""Periodic smoothing spline of a closed planar curve, and its arc length.

The fit is a penalised periodic cubic B-spline (a "P-spline"): one knot per
data point, uniformly spaced in the cumulative chord length ``u`` of the
closed point set, and a penalty on the third differences of the coefficients
(the rate of change of curvature). The penalty weight is chosen by bisection
so that the residual sum of squares of the positions equals
``s = n_points * smoothing**2``: ``smoothing`` is the RMS positional (in
practice lateral) tolerance of the fit [m], the same meaning as the ``s``
argument of :func:`scipy.interpolate.splprep`. Unlike FITPACK's adaptive knot
selection, the knots never become sparse, so corners keep a smooth curvature
profile with no spikes.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.interpolate import BSpline, CubicHermiteSpline
from scipy.sparse.linalg import splu

__all__ = ["PeriodicCurve", "fit_periodic_curve"]

_DEGREE = 3
_PENALTY_ORDER = 3
_LOG_LAMBDA_RANGE = (-10.0, 14.0)
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(5)


def _periodic_basis(u: np.ndarray, period: float, n_basis: int) -> tuple[sparse.csr_matrix, np.ndarray]:
    """Design matrix of a periodic cubic B-spline basis on uniform knots."""
    h = period / n_basis
    knots = h * np.arange(-_DEGREE, n_basis + _DEGREE + 1)
    full = BSpline.design_matrix(u, knots, _DEGREE).tocoo()
    basis = sparse.csr_matrix((full.data, (full.row, full.col % n_basis)),
                              shape=(len(u), n_basis))
    return basis, knots


def _difference_penalty(n_basis: int) -> sparse.csc_matrix:
    """``D^T D`` for periodic differences of order ``_PENALTY_ORDER``."""
    eye = sparse.identity(n_basis, format="csr")
    shift = sparse.csr_matrix((np.ones(n_basis), (np.arange(n_basis), (np.arange(n_basis) + 1) % n_basis)),
                              shape=(n_basis, n_basis))
    diff = eye
    for _ in range(_PENALTY_ORDER):
        diff = (shift - eye) @ diff
    return (diff.T @ diff).tocsc()


def _solve_for_tolerance(basis: sparse.csr_matrix, points: np.ndarray, target: float) -> np.ndarray:
    """Coefficients whose residual sum of squares is closest below ``target``."""
    normal = (basis.T @ basis).tocsc()
    penalty = _difference_penalty(basis.shape[1])
    rhs = basis.T @ points

    def fit(log_lambda: float) -> tuple[np.ndarray, float]:
        coef = splu((normal + 10.0**log_lambda * penalty).tocsc()).solve(rhs)
        return coef, float(((basis @ coef - points) ** 2).sum())

    lo, hi = _LOG_LAMBDA_RANGE
    best, rss = fit(lo)
    if rss >= target:
        return best
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        coef, rss = fit(mid)
        if rss > target:
            hi = mid
        else:
            lo, best = mid, coef
        if hi - lo < 1e-3:
            break
    return best


class PeriodicCurve:
    """A closed C2 planar curve ``r(u)`` with arc-length tables.

    Parameters
    ----------
    spline : scipy.interpolate.BSpline
        Vector-valued cubic spline; periodic with period ``period``.
    period : float
        Parameter period (chord length of the data loop) [m].
    """

    def __init__(self, spline: BSpline, period: float) -> None:
        self.spline = spline
        self.period = float(period)
        self._build_arc_length()

    def _build_arc_length(self) -> None:
        """Arc length s(u) by 5-point Gauss-Legendre quadrature on a fine grid."""
        n_knots = len(self.spline.t) - 2 * _DEGREE - 1
        grid = np.linspace(0.0, self.period, 4 * n_knots + 1)
        half = 0.5 * np.diff(grid)
        mid = 0.5 * (grid[1:] + grid[:-1])
        nodes = mid[:, None] + half[:, None] * _GAUSS_NODES[None, :]
        pieces = (self.speed(nodes.ravel()).reshape(nodes.shape) * _GAUSS_WEIGHTS).sum(axis=1) * half
        self._u_grid = grid
        self._s_grid = np.concatenate([[0.0], np.cumsum(pieces)])
        self._u_of_s = CubicHermiteSpline(self._s_grid, grid, 1.0 / self.speed(grid))

    @property
    def length(self) -> float:
        """Total arc length of the loop [m]."""
        return float(self._s_grid[-1])

    def derivative(self, u: np.ndarray, order: int) -> np.ndarray:
        """(n, 2) derivative of order ``order`` of r at parameters ``u``."""
        return self.spline(np.mod(u, self.period), order)

    def speed(self, u: np.ndarray) -> np.ndarray:
        """|dr/du| at parameters ``u`` [-]."""
        return np.hypot(*self.derivative(u, 1).T)

    def arc_length_at(self, u: np.ndarray) -> np.ndarray:
        """Arc length from ``u = 0`` to parameters ``u`` in [0, period] [m]."""
        return np.interp(u, self._u_grid, self._s_grid)

    def parameter_at(self, s: np.ndarray) -> np.ndarray:
        """Parameters at arc lengths ``s`` in [0, length] [m]."""
        return self._u_of_s(np.clip(s, 0.0, self.length))

    def curvature(self, u: np.ndarray) -> np.ndarray:
        """Signed curvature (x'y'' - y'x'') / |r'|^3 at ``u`` [1/m], > 0 left."""
        d1 = self.derivative(u, 1)
        d2 = self.derivative(u, 2)
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        return cross / np.hypot(d1[:, 0], d1[:, 1]) ** 3


def fit_periodic_curve(points: np.ndarray, smoothing: float) -> tuple[PeriodicCurve, np.ndarray]:
    """Fit a periodic smoothing spline through a closed point set.

    Parameters
    ----------
    points : numpy.ndarray
        (n, 2) positions [m] of a closed loop, first point not repeated, no
        two consecutive points equal.
    smoothing : float
        RMS positional tolerance of the fit [m], >= 0; the residual sum of
        squares is ``n * smoothing**2``.

    Returns
    -------
    curve : PeriodicCurve
        The fitted curve, parametrised by chord length.
    u : numpy.ndarray
        (n,) chord-length parameter of each data point [m].
    """
    closed = np.vstack([points, points[:1]])
    u_all = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(closed, axis=0).T))])
    period, u = u_all[-1], u_all[:-1]
    basis, knots = _periodic_basis(u, period, len(points))
    coef = _solve_for_tolerance(basis, points, len(points) * smoothing**2)
    spline = BSpline(knots, np.vstack([coef, coef[:_DEGREE]]), _DEGREE)
    return PeriodicCurve(spline, period), u
