"""The quasi-steady-state lap kernel (numba, plain arrays, SI units).

Method (SAE 2008-01-2964, "Formula 1 lap time simulator")
---------------------------------------------------------
The lap is cut into ``N`` segments of length ``ds`` between ``N + 1`` nodes;
node ``N`` is node ``0`` again. Speeds live on nodes, forces on segments and
are evaluated at the speed of the segment's first node; each segment is run at
constant force, ``v[i+1]² = v[i]² + 2 a[i] ds`` (explicit in distance).

0. **Cornering limit.** For each segment the largest speed at which both axles
   can supply their share of the lateral force (yaw balance splits it by the
   static weight distribution) with their vertical load from weight, bank and
   downforce, at zero longitudinal acceleration. Found by a bracketed
   closed form per axle (a quadratic in v², see
   :func:`hybridlap.models.tyre.axle_cornering_speed_squared`), iterated on
   the speed-dependent aero data.
1. **Reverse braking lap.** From the node of lowest cornering speed, backwards
   around the whole loop, braking at the friction limit: the whole-car friction
   ellipse (both axles, ideal distribution) plus drag, rolling resistance and
   gradient. This gives the braking envelope, periodic by construction.
2. **Standing lap.** Forward from rest in first gear with the clutch slipping
   at launch speed, at full throttle, capped by the powertrain and by the
   driven rear axle's friction ellipse with its longitudinal load transfer, and
   merged on the fly with the braking envelope: where the traction curve would
   cross the envelope it follows the envelope instead. The merge is done during
   the pass (not after it) so that the gear state, the shift lag and each
   traction zone's best gear follow the merged speed profile.
3. **Flying traction lap.** The same forward pass from the speed the standing
   lap ended with, until it rejoins the standing lap on the envelope; from
   there the two are identical. Repeated with the new end speed until the lap
   ends at the speed it started with (one pass unless the lap is flat out).
4. **Merge.** The merged profile is the output; ``lap_channels`` derives time,
   accelerations, engine operating point and fuel from it.

The geometry of a segment enters through its road factors (gravity normal,
lateral and along the road, curvature in and normal to the road plane), one
row each of the ``road`` array of shape (5, N) built by
:func:`road_factor_array`, so that the passes need no trigonometry.

An optional extra traction force per segment (``extra_force``) is added to the
engine's, inside the same grip cap; the KERS pass uses it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..models.aero import downforce, drag
from ..models.interp import interp_uniform, interp_uniform_2d, interp_uniform_pair
from ..models.loads import (axle_normal_load, body_normal_load, lateral_force_demand,
                            load_transfer_gain, road_factors)
from ..models.powertrain import (best_gear, braking_gear, clutch_engine_speed, fuel_mass_flow,
                                 full_load_torque, tractive_force)
from ..models.resistance import GRAVITY, rolling_resistance
from ..models.kers import (braking_split, cvt_can_transfer, flywheel_speed, flywheel_spin_loss,
                           motor_wheel_force_limit, supercapacitor_loss, supercapacitor_voltage)
from ..models.tyre import (axle_cornering_speed_squared, driven_axle_traction_limit,
                           friction_coefficient)
from . import layout as L

FASTMATH = {"arcp", "contract"}
"""LLVM fast-math flags of the kernels: reciprocal division (a loop-invariant
divisor becomes one reciprocal) and fused multiply-add. Neither assumes away
infinities or NaN, and results stay deterministic."""

MIN_SPEED = 1e-3
"""Floor on node speed [m/s], so that a segment time is always finite."""

NORMAL_G = 0
LATERAL_G = 1
ALONG_G = 2
KAPPA_LAT = 3
KAPPA_NORMAL = 4


@njit(cache=True, fastmath=FASTMATH)
def road_factor_array(curvature, gradient, bank):
    """Road factors of every segment, shape (5, N); see :func:`road_factors`."""
    n = curvature.shape[0]
    out = np.empty((5, n))
    for i in range(n):
        a, b, c, d, e = road_factors(curvature[i], gradient[i], bank[i])
        out[0, i] = a
        out[1, i] = b
        out[2, i] = c
        out[3, i] = d
        out[4, i] = e
    return out


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _aero(v, p, cla_tab, cda_tab):
    """Downforce and drag [N] at speed ``v`` [m/s]."""
    rho = p[L.AIR_DENSITY]
    cla, cda = interp_uniform_pair(v, p[L.AERO_V0], p[L.AERO_DV], cla_tab, cda_tab)
    return downforce(v, rho, cla), drag(v, rho, cda)


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _mu(mu0, p, tyre_load):
    return friction_coefficient(mu0, p[L.LOAD_SENSITIVITY], p[L.NOMINAL_LOAD], tyre_load)


@njit(cache=True, fastmath=FASTMATH)
def cornering_margin(v, road, i, p, cla_tab):
    """Smallest axle grip margin in steady cornering at speed ``v`` on segment ``i`` [N].

    Positive when both axles can hold their share of the lateral force at zero
    longitudinal acceleration. Used to check :func:`max_cornering_speed`.
    """
    m = p[L.MASS]
    fy = abs(lateral_force_demand(m, v, road[KAPPA_LAT, i], road[LATERAL_G, i]))
    nb = body_normal_load(m, v, road[KAPPA_NORMAL, i], road[NORMAL_G, i])
    cla = interp_uniform(v, p[L.AERO_V0], p[L.AERO_DV], cla_tab)
    fz = downforce(v, p[L.AIR_DENSITY], cla)
    wf = p[L.FRONT_WEIGHT]
    af = p[L.AERO_FRONT]
    nf = axle_normal_load(nb, fz, wf, af)
    nr = axle_normal_load(nb, fz, 1.0 - wf, 1.0 - af)
    mf = _mu(p[L.MU_LATERAL], p, 0.5 * nf) * nf - wf * fy
    mr = _mu(p[L.MU_LATERAL], p, 0.5 * nr) * nr - (1.0 - wf) * fy
    return mf if mf < mr else mr


@njit(cache=True, fastmath=FASTMATH)
def _bisect_steady_speed(road, i, p, cla_tab, cda_tab, hi):
    """Fallback: largest speed in [0, hi] at which the car can hold the segment
    steadily, both axles within their lateral grip and the rear able to drive
    (:func:`cornering_margin`, :func:`drive_margin`) [m/s], by bisection."""
    lo = 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if (cornering_margin(mid, road, i, p, cla_tab) >= 0.0
                and drive_margin(mid, road, i, p, cla_tab, cda_tab) >= 0.0):
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-9 * (1.0 + lo):
            break
    return lo


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _drive_factor(v, road, i, p, cla_tab, cda_tab):
    """Share of the rear tyres' lateral grip left while they drive against the resistances.

    Holding a corner at constant speed, the driven rear axle pushes against
    drag, rolling resistance and gradient, F_x = R(v); its friction ellipse then
    leaves μ_y N sqrt(1 − (R / μ_x N)²) laterally. Returns that square root [-].
    """
    fy, nb, fz, fd, fr, fg = _forces(v, road, i, p, cla_tab, cda_tab)
    resist = fd + fr + fg
    if resist <= 0.0:
        return 1.0
    nr = axle_normal_load(nb, fz, 1.0 - p[L.FRONT_WEIGHT], 1.0 - p[L.AERO_FRONT])
    if nr <= 0.0:
        return 0.0
    r = resist / (_mu(p[L.MU_TRACTION], p, 0.5 * nr) * nr)
    return math.sqrt(1.0 - r * r) if r < 1.0 else 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _axle_speed(v, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab, road, i,
                bound, driven):
    """Closed-form cornering speed of one axle with the data taken at ``v`` [m/s].

    For the driven axle the lateral coefficient is reduced by
    :func:`_drive_factor` at ``v``. Returns -1 when the axle cannot hold the
    corner even at rest.
    """
    q = half_rho * interp_uniform(v, p[L.AERO_V0], p[L.AERO_DV], cla_tab)
    mu = p[L.MU_LATERAL]
    if driven:
        mu *= _drive_factor(v, road, i, p, cla_tab, cda_tab)
    u = axle_cornering_speed_squared(mu, p[L.LOAD_SENSITIVITY], p[L.NOMINAL_LOAD],
                                     share_w, share_a, m, ng, lg, kl, kn, q)
    if u < 0.0:
        return -1.0
    return math.sqrt(u) if u < bound * bound else bound


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _axle_fixed_point(v0, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab,
                      road, i, bound, driven, h0, slope):
    """Solve v = h(v) for one axle by the secant method from ``v0`` [m/s].

    ``h`` is the closed-form axle speed with the speed-dependent data read at
    ``v``; ``h0`` is h(v0), already known. The first step uses ``slope``, an
    estimate of h'(v) (for example from the neighbouring segment), so that a
    good start converges in one more evaluation.

    Returns
    -------
    (float, float)
        The speed (-2 when it did not converge, 0 when the axle cannot hold
        the corner) and the last secant estimate of h'.
    """
    v_prev = v0
    r_prev = h0 - v0
    if abs(r_prev) <= 1e-8 * (1.0 + v0):
        return h0, slope
    s = slope if slope < 0.9 else 0.0
    v = v0 + r_prev / (1.0 - s)
    if v > bound:
        v = bound
    elif v <= 0.0:
        v = 0.5 * v0
    for _ in range(60):
        h = _axle_speed(v, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab,
                        road, i, bound, driven)
        if h < 0.0:
            return 0.0, slope
        r = h - v
        dv = v - v_prev
        if dv != 0.0:
            s = 1.0 + (r - r_prev) / dv
        if abs(r) <= 1e-8 * (1.0 + v):
            return h, s
        denom = r - r_prev
        v_next = v - r * dv / denom if denom != 0.0 else h
        if v_next > bound:
            v_next = bound
        elif v_next <= 0.0:
            v_next = 0.5 * v
        v_prev = v
        r_prev = r
        v = v_next
    return -2.0, slope   # no convergence: the caller falls back to bisection


@njit(cache=True, fastmath=FASTMATH)
def max_cornering_speed(road, i, p, cla_tab, cda_tab, guess=-1.0, memo=np.zeros(3)):
    """Largest steady cornering speed on segment ``i`` [m/s].

    Closed form per axle for given data (a quadratic in v², see
    :func:`hybridlap.models.tyre.axle_cornering_speed_squared`), iterated to a
    fixed point on the speed-dependent data by the secant method. The driven
    rear axle must also push against the resistances inside its friction
    ellipse (:func:`_drive_factor`), so the limit is a steady state the car
    can hold. Both axles are solved or checked; the lower speed wins.

    ``guess`` [m/s] is a starting speed (the neighbouring segment's limit) and
    ``memo`` carries, from one segment to the next, the secant slopes of the
    front and rear axle and which axle limited (0 front, 1 rear); it is
    updated in place. Returns ``p[SPEED_BOUND]`` when the segment can be taken
    at that speed laterally, and 0 when it cannot be held even at rest.
    """
    bound = p[L.SPEED_BOUND]
    m = p[L.MASS]
    wf = p[L.FRONT_WEIGHT]
    af = p[L.AERO_FRONT]
    half_rho = 0.5 * p[L.AIR_DENSITY]
    ng = road[NORMAL_G, i]
    lg = road[LATERAL_G, i]
    kl = road[KAPPA_LAT, i]
    kn = road[KAPPA_NORMAL, i]
    if not 0.0 < guess < bound:
        # no neighbouring corner: test the bound, then start from both axles
        if cornering_margin(bound, road, i, p, cla_tab) >= 0.0:
            return bound
        v0 = bound
        hf = _axle_speed(v0, p, wf, af, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab, road, i,
                         bound, False)
        hr = _axle_speed(v0, p, 1.0 - wf, 1.0 - af, half_rho, m, ng, lg, kl, kn, cla_tab,
                         cda_tab, road, i, bound, True)
        if hf < 0.0 or hr < 0.0:
            return 0.0
        first = 1 if hr < hf else 0
        h0 = hr if first == 1 else hf
    else:
        v0 = guess
        first = int(memo[2])
        if first == 1:
            h0 = _axle_speed(v0, p, 1.0 - wf, 1.0 - af, half_rho, m, ng, lg, kl, kn, cla_tab,
                             cda_tab, road, i, bound, True)
        else:
            h0 = _axle_speed(v0, p, wf, af, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab, road,
                             i, bound, False)
        if h0 < 0.0:
            return 0.0
    v = v0
    for k in range(2):
        axle = first if k == 0 else 1 - first
        sw = 1.0 - wf if axle == 1 else wf
        sa = 1.0 - af if axle == 1 else af
        if k == 1:
            h0 = _axle_speed(v, p, sw, sa, half_rho, m, ng, lg, kl, kn, cla_tab, cda_tab, road, i,
                             bound, axle == 1)
            if h0 < 0.0:
                return 0.0
            if h0 >= v:
                break
            v0 = v
        v, memo[axle] = _axle_fixed_point(v0, p, sw, sa, half_rho, m, ng, lg, kl, kn, cla_tab,
                                          cda_tab, road, i, bound, axle == 1, h0, memo[axle])
        memo[2] = axle
        if v < 0.0:
            break
    if v < 0.0:
        v = _bisect_steady_speed(road, i, p, cla_tab, cda_tab, bound)
    return v


@njit(cache=True, fastmath=FASTMATH)
def drive_margin(v, road, i, p, cla_tab, cda_tab):
    """Rear-axle drive margin in steady cornering at speed ``v`` [N].

    Holding a corner at constant speed needs the driven rear axle to push
    against drag, rolling resistance and gradient while it also carries its
    share of the lateral force: the margin is the rear ellipse's longitudinal
    force at zero acceleration minus that resistance.
    """
    fy, nb, fz, fd, fr, fg = _forces(v, road, i, p, cla_tab, cda_tab)
    wf = p[L.FRONT_WEIGHT]
    nr = axle_normal_load(nb, fz, 1.0 - wf, 1.0 - p[L.AERO_FRONT])
    mux = _mu(p[L.MU_TRACTION], p, 0.5 * nr)
    muy = _mu(p[L.MU_LATERAL], p, 0.5 * nr)
    fyr = (1.0 - wf) * fy
    r = nr * nr - (fyr / muy) ** 2
    fx = mux * math.sqrt(r) if r > 0.0 else 0.0
    return fx - (fd + fr + fg)


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _forces(v, road, i, p, cla_tab, cda_tab):
    """The loads and resistances of segment ``i`` at speed ``v`` [m/s].

    Returns
    -------
    fy : float
        Magnitude of the lateral force demand [N].
    nb : float
        Body normal load without aero [N].
    fz, fd, fr, fg : float
        Downforce, drag, rolling resistance and gradient force [N].
    """
    m = p[L.MASS]
    fz, fd = _aero(v, p, cla_tab, cda_tab)
    fy = abs(lateral_force_demand(m, v, road[KAPPA_LAT, i], road[LATERAL_G, i]))
    nb = body_normal_load(m, v, road[KAPPA_NORMAL, i], road[NORMAL_G, i])
    fr = rolling_resistance(v, nb + fz, p[L.ROLL_F0], p[L.ROLL_K])
    fg = m * road[ALONG_G, i]
    return fy, nb, fz, fd, fr, fg


@njit(cache=True, inline="always", fastmath=FASTMATH)
def braking_force_limit(fy, nb, fz, p):
    """Largest tyre braking force [N]: whole-car friction ellipse, ideal balance.

    Parameters are the lateral demand, body load and downforce from
    :func:`_forces` [N].
    """
    n = nb + fz
    mu_y = _mu(p[L.MU_LATERAL], p, 0.25 * n)
    # the ellipse F_b = μ_b N sqrt(1 − (F_y / μ_y N)²), written without a division:
    # both coefficients share the load sensitivity, so μ_b / μ_y is a constant
    fy_max = mu_y * n
    r = fy_max * fy_max - fy * fy
    return p[L.BRAKE_TO_LATERAL] * math.sqrt(r) if r > 0.0 else 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _rear_lateral_capacity(p, n):
    """μ_y(N/2) N of the rear axle at load ``n`` [N], and its derivative in N [-]."""
    s = p[L.LOAD_SENSITIVITY]
    n0 = p[L.NOMINAL_LOAD]
    mu0 = p[L.MU_LATERAL]
    return _mu(mu0, p, 0.5 * n) * n, mu0 * (1.0 - s + s * n / n0)


@njit(cache=True, fastmath=FASTMATH)
def rear_traction_root(a, b, fyr, nr0, p):
    """Largest traction force the rear axle can give, with load transfer [N].

    Solves F = (μ_x/μ_y) sqrt((μ_y(N/2) N)² − F_yr²) with N = A + B F and the
    load-sensitive coefficients at the transferred load N (both share one
    load sensitivity). Start: the closed-form root with the coefficients at
    the steady load ``nr0`` (:func:`driven_axle_traction_limit`); then Newton.

    Parameters
    ----------
    a : float
        A, the rear load at zero net longitudinal force [N].
    b : float
        B, the load-transfer gain [-].
    fyr : float
        Lateral force on the rear axle [N].
    nr0 : float
        Rear load in steady motion [N].
    p : tuple
        Parameters.
    """
    mux = _mu(p[L.MU_TRACTION], p, 0.5 * nr0)
    muy = _mu(p[L.MU_LATERAL], p, 0.5 * nr0)
    f = driven_axle_traction_limit(mux, muy, a, b, fyr)
    if f <= 0.0 or p[L.LOAD_SENSITIVITY] == 0.0:
        return f
    kappa = p[L.TRACTION_TO_LATERAL]
    for _ in range(12):
        n = a + b * f
        psi, dpsi = _rear_lateral_capacity(p, n)
        q = psi * psi - fyr * fyr
        if q <= 0.0:
            return 0.0
        root = math.sqrt(q)
        h = kappa * root - f
        dh = kappa * psi * dpsi * b / root - 1.0
        if dh >= 0.0:
            break
        step = h / dh
        f -= step
        if abs(step) <= 1e-12 * (1.0 + f):
            break
    return f if f > 0.0 else 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def traction_force(demand, fy, nb, fz, p, transfer_gain, resist):
    """The traction force the tyres let the car use for a demand [N].

    The driven rear axle's friction ellipse at its actual load, which grows
    with the traction force itself (longitudinal load transfer N = A + B F):
    when the demand fits, it is returned as it is; otherwise the largest force
    that fits (:func:`rear_traction_root`). The front axle must also keep its
    lateral grip as load moves rearwards.

    Parameters
    ----------
    demand : float
        Engine (and KERS) force offered [N].
    fy, nb, fz : float
        Lateral demand, body load and downforce from :func:`_forces` [N].
    p : tuple
        Parameters.
    transfer_gain : float
        B of :func:`hybridlap.models.loads.load_transfer_gain` in this gear [-].
    resist : float
        Drag, rolling resistance and gradient force [N].
    """
    wf = p[L.FRONT_WEIGHT]
    af = p[L.AERO_FRONT]
    nr0 = axle_normal_load(nb, fz, 1.0 - wf, 1.0 - af)
    b = transfer_gain
    a = nr0 - b * resist
    fyr = (1.0 - wf) * fy
    fx = demand
    n = a + b * demand
    psi, _ = _rear_lateral_capacity(p, n)
    q = psi * psi - fyr * fyr
    kappa = p[L.TRACTION_TO_LATERAL]
    if not math.isfinite(demand) or q < 0.0 or kappa * kappa * q < demand * demand:
        limit = rear_traction_root(a, b, fyr, nr0, p)
        if limit < fx:
            fx = limit
    if b > 0.0:
        nf0 = axle_normal_load(nb, fz, wf, af)
        muyf = _mu(p[L.MU_LATERAL], p, 0.5 * nf0)
        fx_front = resist + (nf0 - wf * fy / muyf) / b
        if fx_front < fx:
            fx = fx_front if fx_front > 0.0 else 0.0
    return fx


@njit(cache=True, fastmath=FASTMATH)
def traction_force_limit(fy, nb, fz, p, transfer_gain, resist):
    """Largest traction force of the driven rear axle [N] (the demand-free form of
    :func:`traction_force`, for checks and reports)."""
    return traction_force(math.inf, fy, nb, fz, p, transfer_gain, resist)


@njit(cache=True, fastmath=FASTMATH)
def transfer_gains(p, meq_tab):
    """Load-transfer gain B per gear [-], see :func:`load_transfer_gain`."""
    out = np.empty(meq_tab.shape[0])
    for g in range(meq_tab.shape[0]):
        out[g] = load_transfer_gain(p[L.MASS], meq_tab[g], p[L.CG_HEIGHT], p[L.WHEELBASE])
    return out


@njit(cache=True, fastmath=FASTMATH)
def _flat_out_curvature(road, p, cla_tab):
    """Curvature below which an unbanked segment holds at the search bound [1/m].

    Both axles' grip at the bound with the track's smallest normal gravity
    (its steepest gradient), divided by their lateral share at the bound; with
    a small safety margin, so that segments below it need no check.
    """
    bound = p[L.SPEED_BOUND]
    ng = road[NORMAL_G, 0]
    for i in range(road.shape[1]):
        if road[NORMAL_G, i] < ng:
            ng = road[NORMAL_G, i]
    m = p[L.MASS]
    fz = downforce(bound, p[L.AIR_DENSITY], interp_uniform(bound, p[L.AERO_V0], p[L.AERO_DV],
                                                           cla_tab))
    wf = p[L.FRONT_WEIGHT]
    af = p[L.AERO_FRONT]
    nf = wf * m * ng + af * fz
    nr = (1.0 - wf) * m * ng + (1.0 - af) * fz
    kf = _mu(p[L.MU_LATERAL], p, 0.5 * nf) * nf / (wf * m * bound * bound)
    kr = _mu(p[L.MU_LATERAL], p, 0.5 * nr) * nr / ((1.0 - wf) * m * bound * bound)
    return (kf if kf < kr else kr) * (1.0 - 1e-9)


@njit(cache=True, fastmath=FASTMATH)
def cornering_limits(road, p, cla_tab, cda_tab, out_segment_limit, out_node_cap):
    """Fill the per-segment cornering speed and the node speed caps [m/s].

    A node's cap is the lower of the limits of the two segments it joins.
    """
    n = road.shape[1]
    # Straight segments first (one check each); the corners are then solved in
    # order of curvature so that each starts from a close neighbour's solution.
    bound = p[L.SPEED_BOUND]
    kappa_flat = _flat_out_curvature(road, p, cla_tab)
    corners = np.empty(n, dtype=np.int64)
    key = np.empty(n)
    nc = 0
    for i in range(n):
        if ((road[LATERAL_G, i] == 0.0 and road[KAPPA_NORMAL, i] == 0.0
             and abs(road[KAPPA_LAT, i]) < kappa_flat)
                or cornering_margin(bound, road, i, p, cla_tab) >= 0.0):
            out_segment_limit[i] = bound
        else:
            corners[nc] = i
            key[nc] = abs(road[KAPPA_LAT, i]) + 1e-3 * abs(road[LATERAL_G, i])
            nc += 1
    order = np.argsort(key[:nc])
    guess = -1.0
    memo = np.zeros(3)
    for j in range(nc):
        i = corners[order[j]]
        v = max_cornering_speed(road, i, p, cla_tab, cda_tab, guess, memo)
        out_segment_limit[i] = v
        guess = v
    for i in range(n):
        a = out_segment_limit[i - 1] if i > 0 else out_segment_limit[n - 1]
        b = out_segment_limit[i]
        out_node_cap[i] = a if a < b else b
    out_node_cap[n] = out_node_cap[0]


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _braking_v2(v, force, ds, total_ratios, meq_tab, radius, down):
    """Squared speed [m²/s²] at the start of a braking segment of length ``ds`` [m]
    that ends at ``v`` [m/s] under a total retarding ``force`` [N].

    At constant force v² is linear in distance; the driver shifts down where
    the engine reaches the downshift speed, so the segment is split at each
    gear's boundary speed and each part uses its gear's equivalent mass. The
    envelope then moves smoothly as a shift point crosses a segment boundary.
    """
    g = braking_gear(v, total_ratios, radius, down)
    lo = v * v
    left = ds
    ng = total_ratios.shape[0]
    while True:
        v2 = lo + 2.0 * left * force / meq_tab[g]
        if g == ng - 1 or force <= 0.0:
            return v2
        b = down * radius / total_ratios[g + 1]       # gear g + 1 holds above this speed
        if v2 <= b * b:
            return v2
        left -= (b * b - lo) * meq_tab[g] / (2.0 * force)
        lo = b * b
        g += 1


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _braking_meq(v_lo, v_hi, total_ratios, meq_tab, radius, down):
    """Equivalent mass [kg] of a braking segment from ``v_hi`` down to ``v_lo``
    [m/s]: each braking gear's mass weighted by its share of the drop in v²
    (as :func:`_braking_v2` integrates it)."""
    g = braking_gear(v_lo, total_ratios, radius, down)
    span = v_hi * v_hi - v_lo * v_lo
    if span <= 0.0:
        return meq_tab[g]
    ng = total_ratios.shape[0]
    lo = v_lo * v_lo
    acc = 0.0
    while True:
        top = v_hi * v_hi
        if g < ng - 1:
            b = down * radius / total_ratios[g + 1]
            if b * b < top:
                top = b * b
        acc += (top - lo) * meq_tab[g]
        if top >= v_hi * v_hi:
            return acc / span
        lo = top
        g += 1


@njit(cache=True, fastmath=FASTMATH)
def braking_envelope(ds, road, p, cla_tab, cda_tab, total_ratios, meq_tab, node_cap, out_vb,
                     out_eval):
    """Reverse braking lap: the periodic braking envelope on nodes [m/s].

    ``out_eval`` receives, per segment, the speed at which its braking forces
    were evaluated [m/s] (the extrapolated mid speed of the segment).
    """
    n = road.shape[1]
    k = 0
    for i in range(n):
        if node_cap[i] < node_cap[k]:
            k = i
    vb_next = node_cap[k]
    out_vb[k] = vb_next
    radius = p[L.WHEEL_RADIUS]
    down = p[L.DOWNSHIFT_SPEED]
    dv_prev = 0.0
    for step in range(1, n + 1):
        i = k - step          # segment i runs from node i to node i+1
        if i < 0:
            i += n
        v = vb_next
        # forces at the segment's mid speed, extrapolated from the last step
        # (second order where the braking is smooth, plain explicit after a cap)
        ve = v + 0.5 * dv_prev
        fy, nb, fz, fd, fr, fg = _forces(ve, road, i, p, cla_tab, cda_tab)
        fb = braking_force_limit(fy, nb, fz, p)
        out_eval[i] = ve
        v2 = _braking_v2(v, fb + fd + fr + fg, ds, total_ratios, meq_tab, radius, down)
        vi = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
        if vi > node_cap[i]:
            vi = node_cap[i]
            dv_prev = 0.0
        else:
            dv_prev = vi - v
        out_vb[i] = vi
        vb_next = vi
    out_vb[n] = out_vb[0]


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _electrical_efficiency(kp, eff_tab, motor_omega):
    """Motor-generator and controller efficiency at a motor speed [-]."""
    return interp_uniform(motor_omega, kp[L.K_EFF_W0], kp[L.K_EFF_DW], eff_tab)


@njit(cache=True, inline="always", fastmath=FASTMATH)
def kers_machine(v, g, w_engine, p, kp, total_ratios, energy, deploy):
    """KERS machine state at speed ``v``: wheel force limit [N] and efficiencies.

    Returns
    -------
    force : float
        Largest wheel force of the machine (motor limits or CVT range) [N].
    motor_omega : float
        Motor speed (flywheel: CVT input speed) [rad/s].
    eta_t : float
        Transmission efficiency between shaft and wheels [-].
    """
    radius = p[L.WHEEL_RADIUS]
    eta_t = kp[L.K_TRANS_EFF]
    if kp[L.K_POSITION] == 0.0:          # E1: turns with the engine, through the gearbox
        omega_m = w_engine * kp[L.K_RATIO]
        per_torque = kp[L.K_RATIO] * total_ratios[g] / radius
        eta_t = eta_t * p[L.EFFICIENCY]
    else:
        omega_m = v * kp[L.K_RATIO] / radius
        per_torque = kp[L.K_RATIO] / radius
    if kp[L.K_TYPE] == 0.0:
        f = motor_wheel_force_limit(omega_m, per_torque, kp[L.K_MAX_POWER], kp[L.K_MAX_TORQUE],
                                    kp[L.K_MAX_SPEED], eta_t, deploy)
    else:
        w_fly = flywheel_speed(energy, kp[L.K_FLY_INERTIA])
        if not cvt_can_transfer(w_fly, omega_m, kp[L.K_CVT_RMIN], kp[L.K_CVT_RMAX]):
            f = 0.0
        else:
            power = kp[L.K_MAX_POWER] * (eta_t if deploy else 1.0 / eta_t)
            f = power / v if v > 0.0 else 0.0
    return f, omega_m, eta_t


@njit(cache=True, inline="always", fastmath=FASTMATH)
def rule_power_at_wheels(kp, eta_t, deploy):
    """The rule power limit expressed at the wheels [W]."""
    if kp[L.R_POWER_AT_MOTOR] == 1.0:
        return kp[L.R_POWER] * (eta_t if deploy else 1.0 / eta_t)
    return kp[L.R_POWER]


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _store_loss(kp, energy, terminal_power):
    """Store loss power [W] at a terminal power: I²R for a supercapacitor."""
    if kp[L.K_TYPE] == 0.0:
        return supercapacitor_loss(terminal_power,
                                   supercapacitor_voltage(energy, kp[L.K_CAPACITANCE]),
                                   kp[L.K_RESISTANCE])
    return 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _spin_loss(kp, energy):
    """Flywheel spin-loss power [W] (0 for an electrical store)."""
    if kp[L.K_TYPE] == 1.0:
        return flywheel_spin_loss(flywheel_speed(energy, kp[L.K_FLY_INERTIA]), kp[L.K_FLY_LOSS_A],
                                  kp[L.K_FLY_LOSS_B])
    return 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def _rear_braking_capacity(fy, nb, fz, p, meq, brake_force, resist):
    """Rear axle friction limit while braking with ``brake_force`` [N].

    The deceleration moves load forward: N_r = N_r0 − m a h / L.
    """
    wf = p[L.FRONT_WEIGHT]
    nr = axle_normal_load(nb, fz, 1.0 - wf, 1.0 - p[L.AERO_FRONT])
    nr -= p[L.MASS] * (brake_force + resist) / meq * p[L.CG_HEIGHT] / p[L.WHEELBASE]
    if nr <= 0.0:
        return 0.0
    mu_y = _mu(p[L.MU_LATERAL], p, 0.5 * nr)
    fyr = (1.0 - wf) * fy
    r = (mu_y * nr) ** 2 - fyr * fyr
    return p[L.BRAKE_TO_LATERAL] * math.sqrt(r) if r > 0.0 else 0.0


@njit(cache=True, inline="always", fastmath=FASTMATH)
def engine_brake_force(v, g, p, ebrake_tab, total_ratios):
    """Closed-throttle engine braking at the wheels [N] in gear ``g``."""
    radius = p[L.WHEEL_RADIUS]
    w = v * total_ratios[g] / radius
    torque = interp_uniform(w, p[L.ENGINE_W0], p[L.ENGINE_DW], ebrake_tab)
    return torque * total_ratios[g] / (radius * p[L.EFFICIENCY])


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _full_load_force(v, ve, g, p, total_ratios, torque_tab):
    """Full-load tractive force in gear ``g`` [N] over a segment entered at ``v``
    and evaluated at ``ve`` [m/s]; zero when the rev limiter cuts at ``v``."""
    radius = p[L.WHEEL_RADIUS]
    rev = p[L.REV_LIMIT]
    w = clutch_engine_speed(v, total_ratios[g], radius, p[L.LAUNCH_SPEED], g == 0)
    if w >= rev:
        return 0.0
    we = clutch_engine_speed(ve, total_ratios[g], radius, p[L.LAUNCH_SPEED], g == 0)
    return tractive_force(full_load_torque(we if we < rev else rev, p[L.ENGINE_W0],
                                           p[L.ENGINE_DW], torque_tab),
                          total_ratios[g], p[L.EFFICIENCY], radius)


@njit(cache=True, fastmath=FASTMATH, inline="always")
def _torque_cut(tyre_force, extra, kforce, cut, e1, gap_kers, gap_cap):
    """A shift's torque cut over the share ``cut`` [-] of a segment (or of its
    part after the shift point).

    The engine's share of ``tyre_force`` [N] (what is left after ``extra`` and
    the KERS force ``kforce`` [N]) is removed over the cut; E1 (``e1``), on the
    engine side of the gearbox, loses its force there too; a KERS that may fill
    the cut (``gap_kers`` [N], its force over the cut, at most ``gap_cap`` [N]
    as a segment mean) gives back what it can.

    Returns
    -------
    (float, float, float)
        Tyre force [N], KERS force [N], and the engine force removed [N].
    """
    fe = tyre_force - extra - kforce
    engine = fe * cut if fe > 0.0 else 0.0
    removed = engine
    if e1 and kforce > 0.0:
        removed_k = kforce * cut
        kforce -= removed_k
        removed += removed_k
    if gap_kers > 0.0 and removed > 0.0:
        k_add = gap_kers * cut
        if k_add > removed:
            k_add = removed
        if k_add > gap_cap:
            k_add = gap_cap
        kforce = k_add
        removed -= k_add
    return tyre_force - removed, kforce, engine


@njit(cache=True, fastmath=FASTMATH)
def forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios, meq_tab,
                 extra_force, vb, vb_eval, v_start, join_clamped, i_start, stop_after,
                 kp, eff_tab, cap_tab, request, budget_zone, budget, state,
                 out_v, out_gear, out_fx, out_favail, out_resist, out_mode, out_clamped,
                 out_eval, out_kers, out_store, out_ebrake, out_front, out_rear, out_rear_cap):
    """Forward traction pass merged with the braking envelope, with optional KERS.

    Forces are evaluated at the segment's mid speed extrapolated from the
    previous step while the car accelerates in one gear, at its entry speed at
    a zone start or after a shift, and, on braking segments, at the speed the
    reverse braking lap used (``vb_eval``), so that braking there is exactly at
    the friction limit; ``out_eval`` records that speed per segment [m/s].
    A traction zone starts in the gear with the largest full-load force,
    picked afresh on every segment on the envelope; an upshift while driving
    (in a segment or at such a pick) cuts the torque for the shift time, which
    costs time only where it lets the car fall below the envelope.

    Runs from node ``i_start`` at ``v_start`` [m/s] to the end of the lap or,
    when ``stop_after`` ≥ 0, to the first node at or after it that sits on the
    envelope (a zone's run, for the lap-time optimiser). Without KERS (``kp[K_ON] == 0``)
    and when ``join_clamped`` is given (length N+1, from an earlier pass), it
    stops at the first node where both this pass and that one sit on the
    envelope, since from there they are the same; pass an empty array to run
    the whole lap.

    With KERS this is the fifth pass of SAE 2008-01-2964: in traction the KERS
    force is added to the engine's, limited by the rules (power at its point of
    measurement, release per lap), a speed-dependent power cap, the machine
    (torque, power and speed; the CVT range for a flywheel), the store's
    energy, the deployment plan (``request`` [W at the wheels] per segment and
    energy budgets per zone), and the rear tyres' grip; KERS is used first
    and the engine fills the rest. In braking the braking-system model splits
    the tyre force into engine braking, KERS harvesting (rear axle only, within
    its friction limit, the rules and the store's room) and the friction brakes
    (front and rear by the brake balance). ``state`` holds the store energy
    [J], the energy released and recovered this lap [J]; it is updated.

    Returns
    -------
    int
        The node where the pass stopped (N when it ran the whole lap).
    """
    n = road.shape[1]
    ng = total_ratios.shape[0]
    radius = p[L.WHEEL_RADIUS]
    eta = p[L.EFFICIENCY]
    rev = p[L.REV_LIMIT]
    launch = p[L.LAUNCH_SPEED]
    up = p[L.UPSHIFT_SPEED]
    down = p[L.DOWNSHIFT_SPEED]
    w0 = p[L.ENGINE_W0]
    dw = p[L.ENGINE_DW]
    kers = kp[L.K_ON] == 1.0
    energy = state[L.S_ENERGY]
    released = state[L.S_RELEASED]
    recovered = state[L.S_RECOVERED]
    e_max = kp[L.K_E_MAX]
    e_min = kp[L.K_E_MIN]
    release_at_store = kp[L.R_RELEASE_AT_STORE] == 1.0
    recovery_at_store = kp[L.R_RECOVERY_AT_STORE] == 1.0
    n_zones = budget.shape[0]
    zone_spent = np.zeros(n_zones)
    v = v_start if v_start < vb[i_start] else vb[i_start]
    if v < MIN_SPEED:
        v = MIN_SPEED
    out_v[i_start] = v
    out_clamped[i_start] = 1 if v >= vb[i_start] else 0
    if kers:
        out_store[i_start] = energy
    smart = kp[L.K_SMART] == 1.0
    fresh = True
    driving = False
    g = 0
    timer = 0.0
    check_join = join_clamped.shape[0] == n + 1 and not kers
    two_ds = 2.0 * ds
    gains = transfer_gains(p, meq_tab)
    w = 0.0
    dv_prev = 0.0
    for i in range(i_start, n):
        # forces at the segment's mid speed, extrapolated from the last step while
        # the car accelerates smoothly in one gear (second order); at a zone start,
        # after a shift or on the envelope, at the entry speed (first order)
        ve = v + 0.5 * dv_prev
        fy, nb, fz, fd, fr, fg = _forces(ve, road, i, p, cla_tab, cda_tab)
        resist = fd + fr + fg
        vcap = vb[i + 1]
        # quick test: if even coasting overshoots the envelope, this segment brakes
        gb = braking_gear(v, total_ratios, radius, down) if fresh else g
        v2_coast = v * v - two_ds * resist / meq_tab[gb]
        kforce = 0.0
        gap_kers = 0.0
        gap_cap = 0.0
        e_draw = 0.0
        shifted = False
        g_next = g
        timer_next = 0.0
        p_seg = math.inf
        if fresh and v2_coast >= vcap * vcap:
            g = gb
            meq = meq_tab[g]
            vn = vcap
            fx = meq * (vcap * vcap - v * v) / two_ds + resist
            favail = 0.0
            mode = L.MODE_COAST
            if fx < 0.0:
                mode = L.MODE_BRAKING
                ve = vb_eval[i]
                fy, nb, fz, fd, fr, fg = _forces(ve, road, i, p, cla_tab, cda_tab)
                resist = fd + fr + fg
                g = braking_gear(ve, total_ratios, radius, down)
                meq = _braking_meq(vcap, v, total_ratios, meq_tab, radius, down)
                fx = meq * (vcap * vcap - v * v) / two_ds + resist
            out_clamped[i + 1] = 1
        else:
            if fresh:
                # on the envelope the gear is picked afresh (the paper's best gear of
                # each traction zone); an upshift while driving still cuts the torque,
                # which costs time only where the cut car falls below the envelope
                g_best = best_gear(v, total_ratios, radius, rev, up, launch, eta, w0, dw,
                                   torque_tab)
                if not driving:
                    timer = 0.0
                elif g_best > g and timer <= 0.0:
                    timer = p[L.SHIFT_TIME]
                g = g_best
            meq = meq_tab[g]
            w = clutch_engine_speed(v, total_ratios[g], radius, launch, g == 0)
            favail = _full_load_force(v, ve, g, p, total_ratios, torque_tab)
            share = 1.0
            if timer > 0.0:
                # the rest of a shift's torque cut from the last segment: the engine's
                # share of the force is removed below, after the tyres' limit, over the
                # part of the segment the cut lasts (as in the segment where it began)
                dt_est = ds / v
                share = 1.0 - timer / dt_est if timer < dt_est else 0.0
            ftrac = favail + extra_force[i]
            saturated = kers and smart and request[i] > 0.0 and traction_force(
                ftrac, fy, nb, fz, p, gains[g], resist) < ftrac
            # (smart: no deployment where the engine alone already saturates the tyres,
            # except to fill the torque cut of an upshift; E1 cannot, as the shift
            # interrupts it too)
            gap_only = saturated and (timer > 0.0 or g < ng - 1) and kp[L.K_POSITION] != 0.0
            if kers and request[i] > 0.0 and (not saturated or gap_only):
                fk, omega_m, eta_t = kers_machine(v, g, w, p, kp, total_ratios, energy, True)
                eta_all = eta_t * _electrical_efficiency(kp, eff_tab, omega_m)
                p_w = rule_power_at_wheels(kp, eta_t, True)
                p_cap = interp_uniform(v, kp[L.R_CAP_V0], kp[L.R_CAP_DV], cap_tab)
                if p_cap < p_w:
                    p_w = p_cap
                if request[i] < p_w:
                    p_w = request[i]
                p_seg = p_w
                # energy caps for this segment, as wheel work F ds [J]
                e_cap = (energy - e_min) * eta_all
                rem = kp[L.R_RELEASE] - released
                if rem < 0.0:
                    rem = 0.0
                rem_w = rem * eta_all if release_at_store else rem
                if rem_w < e_cap:
                    e_cap = rem_w
                z = budget_zone[i]
                if z >= 0:
                    zr = budget[z] - zone_spent[z]
                    zr_w = zr * eta_all if release_at_store else zr
                    if zr_w < e_cap:
                        e_cap = zr_w
                if e_cap < 0.0:
                    e_cap = 0.0
                fe_cap = e_cap / ds
                fk_machine = fk
                if fe_cap < fk:
                    fk = fe_cap
                # power at the wheels over the segment, F (v + v_next) / 2 <= P: predict
                # v_next with F = min(machine, P / v), then correct with the predicted
                # mean speed (the corrected force is smaller, so its v_next is too)
                fp = p_w / v
                f0 = fp if fp < fk else fk
                tot = traction_force(ftrac + f0, fy, nb, fz, p, gains[g], resist)
                v2p = v * v + two_ds * (tot - resist) / meq
                vnp = math.sqrt(v2p) if v2p > v * v else v
                fp = 2.0 * p_w / (v + vnp)
                if fp < fk:
                    fk = fp
                if fk > 0.0 and kp[L.K_TYPE] == 0.0:
                    # the store's own I²R loss, at the shortest time the segment can take
                    dt_min = two_ds / (v + vnp)
                    volt = supercapacitor_voltage(energy, kp[L.K_CAPACITANCE])
                    avail = energy - e_min
                    terminal = fk * ds / eta_all
                    cq = kp[L.K_RESISTANCE] / (volt * volt * dt_min) if volt > 0.0 else 0.0
                    if terminal + cq * terminal * terminal > avail:
                        if cq > 0.0:
                            terminal = (math.sqrt(1.0 + 4.0 * cq * avail) - 1.0) / (2.0 * cq)
                        else:
                            terminal = avail
                        fk = terminal * eta_all / ds if terminal > 0.0 else 0.0
                kforce = fk if fk > 0.0 else 0.0
                if saturated:
                    # kept for an upshift's torque cut, if one comes: the machine's force
                    # over the cut, within the energy left (as an average over the segment)
                    gap_kers = fk_machine if fk_machine < fp else fp
                    gap_cap = kforce
                    kforce = 0.0
            fx = traction_force(ftrac + kforce, fy, nb, fz, p, gains[g], resist)
            if kforce > fx:
                kforce = fx if fx > 0.0 else 0.0
            v2 = v * v + two_ds * (fx - resist) / meq
            vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
            mode = L.MODE_TRACTION
            shifted = False
            e1 = kers and kp[L.K_POSITION] == 0.0
            if share < 1.0:
                fx, kforce, engine = _torque_cut(fx, extra_force[i], kforce, 1.0 - share, e1,
                                                 gap_kers, gap_cap)
                favail -= engine
                v2 = v * v + two_ds * (fx - resist) / meq
                vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
            if timer <= 0.0 and g < ng - 1:
                # upshift at the point of the segment where the engine reaches the
                # upshift speed: the segment splits there. Up to it the car drives in
                # gear g; from it, in gear g + 1 with the torque cut for the shift time
                # t_s, treated as a cut carried into the next segment is (the cut's share
                # of the rest of the segment from its entry speed), so the result does not
                # jump when the shift point crosses a segment boundary
                v_up = up * radius / total_ratios[g]
                if v < v_up <= vn:
                    frac = (v_up * v_up - v * v) / (vn * vn - v * v)
                    d2 = ds * (1.0 - frac)
                    t2 = d2 / v_up
                    cut = p[L.SHIFT_TIME] / t2 if t2 > p[L.SHIFT_TIME] else 1.0
                    # (the second part keeps the segment's loads and resistance, evaluated
                    # at ``ve``; the engine's force is taken at the shift point)
                    fav2 = _full_load_force(v_up, v_up, g + 1, p, total_ratios, torque_tab)
                    k2 = kforce
                    fx2 = traction_force(fav2 + extra_force[i] + k2, fy, nb, fz, p,
                                         gains[g + 1], resist)
                    if k2 > fx2:
                        k2 = fx2 if fx2 > 0.0 else 0.0
                    fx2, k2, engine = _torque_cut(fx2, extra_force[i], k2, cut, e1, gap_kers,
                                                  gap_cap)
                    fav2 -= engine
                    v2 = v_up * v_up + 2.0 * d2 * (fx2 - resist) / meq_tab[g + 1]
                    vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
                    k_mean = frac * kforce + (1.0 - frac) * k2
                    if k_mean > 0.0 and k_mean * (v + vn) > 2.0 * p_seg and frac < 1.0:
                        # the higher gear's lighter driveline sped the car past the speed
                        # the KERS power was sized for: less KERS after the shift point
                        cut_k = (k_mean - 2.0 * p_seg / (v + vn)) / (1.0 - frac)
                        if cut_k > k2:
                            cut_k = k2
                        k2 -= cut_k
                        fx2 -= cut_k
                        v2 = v_up * v_up + 2.0 * d2 * (fx2 - resist) / meq_tab[g + 1]
                        vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
                    # the segment's record: distance-weighted means of the two parts, and
                    # the tyre force that gives its speed change in gear g (as recorded)
                    kforce = frac * kforce + (1.0 - frac) * k2
                    favail = frac * favail + (1.0 - frac) * fav2
                    fx = meq * (vn * vn - v * v) / two_ds + resist
                    if fx - extra_force[i] - kforce > favail:
                        favail = fx - extra_force[i] - kforce
                    g_next = g + 1
                    timer_next = p[L.SHIFT_TIME] - t2 if t2 < p[L.SHIFT_TIME] else 0.0
                    shifted = True
            if vn >= vcap:
                vn = vcap
                fx = meq * (vn * vn - v * v) / two_ds + resist
                if fx < 0.0:
                    ve = vb_eval[i]
                    fy, nb, fz, fd, fr, fg = _forces(ve, road, i, p, cla_tab, cda_tab)
                    resist = fd + fr + fg
                    g = braking_gear(ve, total_ratios, radius, down)
                    meq = _braking_meq(vn, v, total_ratios, meq_tab, radius, down)
                    fx = meq * (vn * vn - v * v) / two_ds + resist
                    mode = L.MODE_BRAKING
                    kforce = 0.0
                elif kforce > fx:
                    kforce = fx
                out_clamped[i + 1] = 1
                fresh = True
            else:
                out_clamped[i + 1] = 0
                fresh = False
                if fx <= 0.0:
                    mode = L.MODE_COAST
        dt = two_ds / (v + vn)
        if kers:
            if kforce > 0.0:
                # deploy accounting: wheel work F ds; terminal energy F ds / (η_t η_e)
                _, omega_m, eta_t = kers_machine(v, g, w, p, kp, total_ratios, energy, True)
                eta_all = eta_t * _electrical_efficiency(kp, eff_tab, omega_m)
                work = kforce * ds
                terminal = work / eta_all
                loss = _store_loss(kp, energy, terminal / dt) * dt
                if terminal + loss > energy - e_min and terminal + loss > 0.0:
                    # a last guard (the force was sized for the shortest segment time):
                    # less KERS, the engine fills what the tyres allow, the step is rerun
                    scale = (energy - e_min) / (terminal + loss)
                    if scale < 0.0:
                        scale = 0.0
                    kforce *= scale
                    fx = traction_force(favail + extra_force[i] + kforce, fy, nb, fz, p,
                                        gains[g], resist)
                    v2 = v * v + two_ds * (fx - resist) / meq
                    vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
                    if vn > vcap:
                        vn = vcap
                        fx = meq * (vn * vn - v * v) / two_ds + resist
                        if kforce > fx:
                            kforce = fx if fx > 0.0 else 0.0
                    dt = two_ds / (v + vn)
                    work = kforce * ds
                    terminal = work / eta_all
                    loss = _store_loss(kp, energy, terminal / dt) * dt
                e_draw = terminal + loss
                energy -= e_draw
                released += terminal if release_at_store else work
                z = budget_zone[i]
                if z >= 0:
                    zone_spent[z] += terminal if release_at_store else work
                out_kers[i] = kforce
            elif mode == L.MODE_BRAKING:
                fb = -fx
                fe = engine_brake_force(ve, g, p, ebrake_tab, total_ratios)
                fh, omega_m, eta_t = kers_machine(ve, g, ve * total_ratios[g] / radius, p, kp,
                                                   total_ratios, energy, False)
                eta_all = eta_t * _electrical_efficiency(kp, eff_tab, omega_m)
                p_w = rule_power_at_wheels(kp, eta_t, False)
                if p_w / v < fh:       # at the entry (highest) speed of the segment
                    fh = p_w / v
                room = (e_max - energy) / (eta_all * ds)
                if room < fh:
                    fh = room
                rem = kp[L.R_RECOVERY] - recovered
                rem_f = rem / (eta_all * ds) if recovery_at_store else rem / ds
                if rem_f < fh:
                    fh = rem_f
                if fh < 0.0:
                    fh = 0.0
                cap_r = _rear_braking_capacity(fy, nb, fz, p, meq, fb, resist)
                e_f, h_f, front, rear = braking_split(fb, fe, fh, p[L.BRAKE_FRONT], cap_r,
                                                     kp[L.K_ENFORCE_REAR] == 1.0)
                work = h_f * ds
                terminal = work * eta_all
                loss = _store_loss(kp, energy, terminal / dt) * dt
                gain = terminal - loss
                if gain > 0.0:
                    energy += gain
                recovered += terminal if recovery_at_store else work
                out_kers[i] = -h_f
                out_ebrake[i] = e_f
                out_front[i] = front
                out_rear[i] = rear
                out_rear_cap[i] = cap_r
            else:
                out_kers[i] = 0.0
            if mode != L.MODE_BRAKING:
                out_ebrake[i] = 0.0
                out_front[i] = 0.0
                out_rear[i] = 0.0
                out_rear_cap[i] = 0.0
            spin = _spin_loss(kp, energy) * dt
            energy -= spin
            if energy < 0.0:
                energy = 0.0
            out_store[i + 1] = energy
        out_v[i + 1] = vn
        out_eval[i] = ve
        out_gear[i] = g
        out_fx[i] = fx
        out_favail[i] = favail
        out_resist[i] = resist
        out_mode[i] = mode
        driving = mode == L.MODE_TRACTION
        if shifted:
            out_gear[i] = g
            g = g_next
            timer = timer_next
        else:
            if timer > 0.0:
                timer -= dt
                if timer < 0.0:
                    timer = 0.0
            if timer <= 0.0 and not fresh:
                wn = vn * total_ratios[g] / radius
                if wn >= up and g < ng - 1:
                    g += 1
                    timer = p[L.SHIFT_TIME]
                elif wn < down and g > 0:
                    g -= 1
                    timer = p[L.SHIFT_TIME]
        dv_prev = vn - v if (not fresh and not shifted and mode == L.MODE_TRACTION
                             and g == out_gear[i]) else 0.0
        v = vn
        if (check_join and fresh and join_clamped[i + 1] == 1) or (
                stop_after >= 0 and fresh and i + 1 >= stop_after):
            state[L.S_ENERGY] = energy
            state[L.S_RELEASED] = released
            state[L.S_RECOVERED] = recovered
            return i + 1
    state[L.S_ENERGY] = energy
    state[L.S_RELEASED] = released
    state[L.S_RECOVERED] = recovered
    return n


@njit(cache=True, fastmath=FASTMATH)
def no_kers():
    """Placeholder KERS arguments for a lap without KERS."""
    kp = np.zeros(L.N_KERS_PARAMS)
    return (kp, np.ones(2), np.full(2, np.inf), np.empty(0), np.empty(0, dtype=np.int64),
            np.empty(0), np.zeros(L.N_STATE))


@njit(cache=True, fastmath=FASTMATH)
def simulate_lap_kernel(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                        meq_tab, extra_force, node_cap_extra, start_speed, start_node, kp,
                        out_v, out_gear, out_fx, out_favail, out_resist, out_mode,
                        out_segment_limit, out_vb, out_vb_eval, out_eval, work_clamped):
    """Run the four passes of a lap without KERS and fill the merged lap.

    Parameters
    ----------
    ds : float
        Segment length [m].
    road : ndarray, shape (5, N)
        Road factors from :func:`road_factor_array`.
    p : tuple
        Parameters, see :mod:`hybridlap.solver.layout`.
    cla_tab, cda_tab : ndarray
        C_L A and C_D A on the aero speed grid [m²].
    torque_tab, ebrake_tab : ndarray
        Full-load and engine-braking torque on the engine speed grid [N·m].
    total_ratios, meq_tab : ndarray, shape (n_gears,)
        Overall ratio [-] and equivalent mass [kg] per gear.
    extra_force : ndarray, shape (N,)
        Extra traction force per segment [N], zeros for none.
    node_cap_extra : ndarray, shape (N+1,) or (0,)
        Extra node speed caps [m/s] (a pit lane's limit, a stop), on top of
        the cornering limits; empty for none.
    start_speed : float
        < 0: the flying lap. >= 0: one pass from this speed [m/s] at node
        ``start_node`` to the end of the lap (0 at node 0: the standing lap);
        nodes before ``start_node`` are left as they are.
    kp : tuple
        KERS parameters with ``K_ON = 0`` (see :func:`no_kers`).
    out_* : ndarray
        Filled in place: node speed (N+1) [m/s]; per segment gear, tyre
        longitudinal force [N] (> 0 traction, < 0 braking), available engine
        force [N], resistance [N], mode; cornering limit [m/s]; braking
        envelope (N+1) [m/s]; the speeds at which the braking lap and the
        merged lap evaluated each segment's forces [m/s].
    work_clamped : ndarray of int8, shape (2, N+1)
        Scratch space.

    Returns
    -------
    int
        Number of flying passes run (0 for a standing lap).
    """
    n = road.shape[1]
    node_cap = np.empty(n + 1)
    cornering_limits(road, p, cla_tab, cda_tab, out_segment_limit, node_cap)
    if node_cap_extra.shape[0] == n + 1:
        for j in range(n + 1):
            if node_cap_extra[j] < node_cap[j]:
                node_cap[j] = node_cap_extra[j]
    braking_envelope(ds, road, p, cla_tab, cda_tab, total_ratios, meq_tab, node_cap, out_vb,
                     out_vb_eval)
    _, eff, cap, req, bz, bud, state = no_kers()
    empty = np.empty(0)
    no_join = np.empty(0, dtype=np.int8)
    stand = work_clamped[0]
    first = start_node if start_speed >= 0.0 else 0
    v_first = start_speed if start_speed > 0.0 else 0.0
    forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios, meq_tab,
                 extra_force, out_vb, out_vb_eval, v_first, no_join, first, -1, kp, eff, cap, req, bz, bud, state, out_v, out_gear, out_fx,
                 out_favail, out_resist, out_mode, stand, out_eval, empty, empty, empty, empty,
                 empty, empty)
    if start_speed >= 0.0:
        return 0
    fly = work_clamped[1]
    passes = 0
    for _ in range(200):
        v0 = out_v[n]
        passes += 1
        stop = forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                            meq_tab, extra_force, out_vb, out_vb_eval, v0, stand, 0,
                            -1, kp, eff, cap, req, bz, bud, state, out_v, out_gear, out_fx,
                            out_favail, out_resist, out_mode, fly, out_eval, empty, empty, empty,
                            empty, empty, empty)
        # the pass wrote its flags up to where it joined the last one; beyond that
        # node the two laps are the same, so the last pass's flags stay
        for j in range(stop + 1):
            stand[j] = fly[j]
        if abs(out_v[n] - out_v[0]) <= 1e-9 * (1.0 + out_v[0]):
            break
    return passes


@njit(cache=True, fastmath=FASTMATH)
def kers_lap_kernel(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                    meq_tab, extra_force, vb, vb_eval, v_start, periodic, kp, eff_tab, cap_tab,
                    request, budget_zone, budget, state,
                    out_v, out_gear, out_fx, out_favail, out_resist, out_mode, work_clamped,
                    out_eval, out_kers, out_store, out_ebrake, out_front, out_rear,
                    out_rear_cap):
    """The fifth pass: the lap with KERS, from the braking envelope of the merged lap.

    Starts at ``v_start`` [m/s] (the merged lap's start speed) with the store
    state in ``state``; when ``periodic`` (a flying lap) it repeats the pass
    from the speed it ended with until the lap ends at the speed it started
    with. ``state`` is reset to its
    initial value before each repeat and holds the end-of-lap state on return.

    Returns
    -------
    int
        Number of passes run.
    """
    n = road.shape[1]
    no_join = np.empty(0, dtype=np.int8)
    initial = state.copy()
    v0 = v_start
    passes = 0
    for _ in range(50):
        passes += 1
        state[:] = initial
        forward_pass(ds, road, p, cla_tab, cda_tab, torque_tab, ebrake_tab, total_ratios,
                     meq_tab, extra_force, vb, vb_eval, v0, no_join, 0, -1, kp, eff_tab,
                     cap_tab,
                     request, budget_zone, budget, state, out_v, out_gear, out_fx, out_favail,
                     out_resist, out_mode, work_clamped, out_eval, out_kers, out_store,
                     out_ebrake, out_front, out_rear, out_rear_cap)
        if not periodic or abs(out_v[n] - out_v[0]) <= 1e-9 * (1.0 + out_v[0]):
            break
        v0 = out_v[n]
    return passes


@njit(cache=True, fastmath=FASTMATH)
def braking_channels(ds, road, p, cla_tab, cda_tab, ebrake_tab, total_ratios, meq_tab, v, gear,
                     fx, mode, out_ebrake, out_front, out_rear, out_rear_cap):
    """The braking-system split of a lap without KERS (engine braking and friction brakes).

    ``v`` is the per-segment speed at which the lap evaluated its forces [m/s].
    """
    n = road.shape[1]
    for i in range(n):
        if mode[i] != L.MODE_BRAKING:
            out_ebrake[i] = 0.0
            out_front[i] = 0.0
            out_rear[i] = 0.0
            out_rear_cap[i] = 0.0
            continue
        fy, nb, fz, fd, fr, fg = _forces(v[i], road, i, p, cla_tab, cda_tab)
        fb = -fx[i]
        g = gear[i]
        fe = engine_brake_force(v[i], g, p, ebrake_tab, total_ratios)
        cap_r = _rear_braking_capacity(fy, nb, fz, p, meq_tab[g], fb, fd + fr + fg)
        e_f, _, front, rear = braking_split(fb, fe, 0.0, p[L.BRAKE_FRONT], cap_r, False)
        out_ebrake[i] = e_f
        out_front[i] = front
        out_rear[i] = rear
        out_rear_cap[i] = cap_r


@njit(cache=True, fastmath=FASTMATH)
def lap_channels(ds, road, p, fuel_tab, total_ratios, extra_force, v, gear, fx, favail,
                 out_dt, out_ax, out_ay, out_omega, out_torque, out_throttle, out_fuel_flow):
    """Derive the time step, accelerations, engine operating point and fuel flow.

    Returns
    -------
    (float, float)
        Lap time [s] and fuel used [kg].
    """
    n = road.shape[1]
    radius = p[L.WHEEL_RADIUS]
    eta = p[L.EFFICIENCY]
    launch = p[L.LAUNCH_SPEED]
    lap_time = 0.0
    fuel = 0.0
    for i in range(n):
        dt = 2.0 * ds / (v[i] + v[i + 1])
        out_dt[i] = dt
        out_ax[i] = (v[i + 1] * v[i + 1] - v[i] * v[i]) / (2.0 * ds)
        out_ay[i] = v[i] * v[i] * road[KAPPA_LAT, i]
        g = gear[i]
        w = clutch_engine_speed(v[i], total_ratios[g], radius, launch, g == 0)
        fe = 0.0
        if fx[i] > 0.0:
            fe = fx[i] - extra_force[i]
            if fe < 0.0:
                fe = 0.0
            if fe > favail[i]:
                fe = favail[i]
        torque = fe * radius / (total_ratios[g] * eta)
        out_omega[i] = w
        out_torque[i] = torque
        out_throttle[i] = fe / favail[i] if favail[i] > 0.0 else 0.0
        if fx[i] > 0.0 and favail[i] > 0.0:
            # driving: the throttle is open even where KERS carries all the force, so the
            # engine burns at least its friction fuel (the map at zero torque)
            flow = interp_uniform_2d(w, torque, p[L.FUEL_W0], p[L.FUEL_DW], p[L.FUEL_T0],
                                     p[L.FUEL_DT], fuel_tab)
        else:
            flow = fuel_mass_flow(w, torque, p[L.FUEL_W0], p[L.FUEL_DW], p[L.FUEL_T0],
                                  p[L.FUEL_DT], fuel_tab, p[L.OVERRUN_FLOW])
        out_fuel_flow[i] = flow
        lap_time += dt
        fuel += flow * dt
    return lap_time, fuel


__all__ = ["simulate_lap_kernel", "kers_lap_kernel", "braking_channels", "no_kers", "lap_channels", "max_cornering_speed", "cornering_margin",
           "braking_force_limit", "traction_force_limit", "road_factor_array", "GRAVITY"]
