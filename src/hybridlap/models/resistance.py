"""Road resistances: rolling resistance and the gradient force."""

from __future__ import annotations

import math

from numba import njit

GRAVITY = 9.80665
"""Standard gravity g [m/s²] (CGPM 1901)."""


@njit(cache=True, inline="always")
def rolling_resistance(speed, normal_load, f0, k):
    """Rolling resistance F_r = (f0 + K v²) N, Eq. (2) in SAE 2008-01-2964.

    Parameters
    ----------
    speed : float
        [m/s].
    normal_load : float
        Total vertical load on the tyres N, downforce included [N].
    f0 : float
        Rolling resistance coefficient at rest [-].
    k : float
        Speed coefficient K [s²/m²].

    Returns
    -------
    float
        Rolling resistance force [N].
    """
    return (f0 + k * speed * speed) * normal_load


@njit(cache=True, inline="always")
def gradient_force(mass, gradient):
    """Component of weight along the road, m g sin θ.

    Parameters
    ----------
    mass : float
        Vehicle mass [kg].
    gradient : float
        Road slope angle θ [rad], positive uphill.

    Returns
    -------
    float
        Force opposing the motion [N] (negative downhill).
    """
    return mass * GRAVITY * math.sin(gradient)
