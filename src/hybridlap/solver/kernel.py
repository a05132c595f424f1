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
from ..models.interp import interp_uniform, interp_uniform_pair
from ..models.loads import (axle_normal_load, body_normal_load, lateral_force_demand,
                            load_transfer_gain, road_factors)
from ..models.powertrain import (best_gear, braking_gear, clutch_engine_speed, fuel_mass_flow,
                                 full_load_torque, tractive_force)
from ..models.resistance import GRAVITY, rolling_resistance
from ..models.tyre import (axle_cornering_speed_squared, driven_axle_traction_limit,
                           friction_coefficient)
from . import layout as L

MIN_SPEED = 1e-3
"""Floor on node speed [m/s], so that a segment time is always finite."""

NORMAL_G = 0
LATERAL_G = 1
ALONG_G = 2
KAPPA_LAT = 3
KAPPA_NORMAL = 4


@njit(cache=True)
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


@njit(cache=True, inline="always")
def _aero(v, p, cla_tab, cda_tab):
    """Downforce and drag [N] at speed ``v`` [m/s]."""
    rho = p[L.AIR_DENSITY]
    cla, cda = interp_uniform_pair(v, p[L.AERO_V0], p[L.AERO_DV], cla_tab, cda_tab)
    return downforce(v, rho, cla), drag(v, rho, cda)


@njit(cache=True, inline="always")
def _mu(mu0, p, tyre_load):
    return friction_coefficient(mu0, p[L.LOAD_SENSITIVITY], p[L.NOMINAL_LOAD], tyre_load)


@njit(cache=True)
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


@njit(cache=True)
def _bisect_cornering(road, i, p, cla_tab, hi):
    """Fallback: largest speed in [0, hi] with a non-negative cornering margin [m/s]."""
    lo = 0.0
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if cornering_margin(mid, road, i, p, cla_tab) >= 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-9 * (1.0 + lo):
            break
    return lo


@njit(cache=True, inline="always")
def _axle_speed(v, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, bound):
    """Closed-form cornering speed of one axle with C_L A taken at ``v`` [m/s].

    Returns -1 when the axle cannot hold the corner even at rest.
    """
    q = half_rho * interp_uniform(v, p[L.AERO_V0], p[L.AERO_DV], cla_tab)
    u = axle_cornering_speed_squared(p[L.MU_LATERAL], p[L.LOAD_SENSITIVITY], p[L.NOMINAL_LOAD],
                                     share_w, share_a, m, ng, lg, kl, kn, q)
    if u < 0.0:
        return -1.0
    return math.sqrt(u) if u < bound * bound else bound


@njit(cache=True, inline="always")
def _axle_fixed_point(v0, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, bound):
    """Solve v = h(v) for one axle by the secant method from ``v0`` [m/s].

    ``h`` is the closed-form axle speed with the aero data read at ``v``.
    """
    v_prev = v0
    h = _axle_speed(v_prev, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, bound)
    if h < 0.0:
        return 0.0
    r_prev = h - v_prev
    v = h
    if abs(r_prev) <= 1e-8 * (1.0 + v_prev):
        return v
    for _ in range(60):
        h = _axle_speed(v, p, share_w, share_a, half_rho, m, ng, lg, kl, kn, cla_tab, bound)
        if h < 0.0:
            return 0.0
        r = h - v
        if abs(r) <= 1e-8 * (1.0 + v):
            return h
        denom = r - r_prev
        v_next = v - r * (v - v_prev) / denom if denom != 0.0 else h
        if v_next > bound:
            v_next = bound
        elif v_next <= 0.0:
            v_next = 0.5 * v
        v_prev = v
        r_prev = r
        v = v_next
    return -2.0   # no convergence: the caller falls back to bisection


@njit(cache=True)
def max_cornering_speed(road, i, p, cla_tab, guess=-1.0):
    """Largest steady cornering speed on segment ``i`` [m/s].

    Closed form per axle for a given C_L A (a quadratic in v²), iterated to a
    fixed point on the speed-dependent aero data by the secant method, started
    from ``guess`` [m/s] (for example the neighbouring segment's limit). The
    axle that saturates first at the first estimate is solved first, then the
    other is checked at that speed. Returns ``p[SPEED_BOUND]`` when the segment
    can be taken at that speed and 0 when it cannot be held even at rest.
    """
    bound = p[L.SPEED_BOUND]
    m = p[L.MASS]
    if cornering_margin(bound, road, i, p, cla_tab) >= 0.0:
        return bound
    wf = p[L.FRONT_WEIGHT]
    af = p[L.AERO_FRONT]
    half_rho = 0.5 * p[L.AIR_DENSITY]
    ng = road[NORMAL_G, i]
    lg = road[LATERAL_G, i]
    kl = road[KAPPA_LAT, i]
    kn = road[KAPPA_NORMAL, i]
    v0 = guess if 0.0 < guess < bound else bound
    hf = _axle_speed(v0, p, wf, af, half_rho, m, ng, lg, kl, kn, cla_tab, bound)
    hr = _axle_speed(v0, p, 1.0 - wf, 1.0 - af, half_rho, m, ng, lg, kl, kn, cla_tab, bound)
    if hf < 0.0 or hr < 0.0:
        return 0.0
    first_w, first_a, other_w, other_a = wf, af, 1.0 - wf, 1.0 - af
    if hr < hf:
        first_w, first_a, other_w, other_a = other_w, other_a, first_w, first_a
    v = _axle_fixed_point(v0, p, first_w, first_a, half_rho, m, ng, lg, kl, kn, cla_tab, bound)
    if v >= 0.0:
        h_other = _axle_speed(v, p, other_w, other_a, half_rho, m, ng, lg, kl, kn, cla_tab,
                              bound)
        if h_other < v:
            v = _axle_fixed_point(v, p, other_w, other_a, half_rho, m, ng, lg, kl, kn, cla_tab,
                                  bound)
    if v < 0.0 or v >= bound:
        return _bisect_cornering(road, i, p, cla_tab, bound)
    return v


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def traction_force_limit(fy, nb, fz, p, transfer_gain, resist):
    """Largest traction force of the driven rear axle [N].

    Includes the longitudinal load transfer (closed form, see
    :func:`hybridlap.models.tyre.driven_axle_traction_limit`), one update of
    the load-sensitive friction coefficient at the loaded axle, and the front
    axle's need to keep its lateral grip as load moves rearwards.

    Parameters
    ----------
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
    nf0 = axle_normal_load(nb, fz, wf, af)
    nr0 = axle_normal_load(nb, fz, 1.0 - wf, 1.0 - af)
    b = transfer_gain
    a = nr0 - b * resist
    fyr = (1.0 - wf) * fy
    mux = _mu(p[L.MU_TRACTION], p, 0.5 * nr0)
    muy = _mu(p[L.MU_LATERAL], p, 0.5 * nr0)
    fx = driven_axle_traction_limit(mux, muy, a, b, fyr)
    nr1 = a + b * fx
    mux = _mu(p[L.MU_TRACTION], p, 0.5 * nr1)
    muy = _mu(p[L.MU_LATERAL], p, 0.5 * nr1)
    fx = driven_axle_traction_limit(mux, muy, a, b, fyr)
    if b > 0.0:
        muyf = _mu(p[L.MU_LATERAL], p, 0.5 * nf0)
        fx_front = resist + (nf0 - wf * fy / muyf) / b
        if fx_front < fx:
            fx = fx_front if fx_front > 0.0 else 0.0
    return fx


@njit(cache=True)
def transfer_gains(p, meq_tab):
    """Load-transfer gain B per gear [-], see :func:`load_transfer_gain`."""
    out = np.empty(meq_tab.shape[0])
    for g in range(meq_tab.shape[0]):
        out[g] = load_transfer_gain(p[L.MASS], meq_tab[g], p[L.CG_HEIGHT], p[L.WHEELBASE])
    return out


@njit(cache=True)
def cornering_limits(road, p, cla_tab, out_segment_limit, out_node_cap):
    """Fill the per-segment cornering speed and the node speed caps [m/s].

    A node's cap is the lower of the limits of the two segments it joins.
    """
    n = road.shape[1]
    guess = -1.0
    for i in range(n):
        v = max_cornering_speed(road, i, p, cla_tab, guess)
        out_segment_limit[i] = v
        guess = v
    for i in range(n):
        a = out_segment_limit[i - 1] if i > 0 else out_segment_limit[n - 1]
        b = out_segment_limit[i]
        out_node_cap[i] = a if a < b else b
    out_node_cap[n] = out_node_cap[0]


@njit(cache=True)
def braking_envelope(ds, road, p, cla_tab, cda_tab, total_ratios, meq_tab, node_cap, out_vb):
    """Reverse braking lap: the periodic braking envelope on nodes [m/s]."""
    n = road.shape[1]
    k = 0
    for i in range(n):
        if node_cap[i] < node_cap[k]:
            k = i
    vb_next = node_cap[k]
    out_vb[k] = vb_next
    radius = p[L.WHEEL_RADIUS]
    down = p[L.DOWNSHIFT_SPEED]
    two_ds_inv_meq = 2.0 * ds / meq_tab
    for step in range(1, n + 1):
        i = k - step          # segment i runs from node i to node i+1
        if i < 0:
            i += n
        v = vb_next
        g = braking_gear(v, total_ratios, radius, down)
        fy, nb, fz, fd, fr, fg = _forces(v, road, i, p, cla_tab, cda_tab)
        fb = braking_force_limit(fy, nb, fz, p)
        v2 = v * v + (fb + fd + fr + fg) * two_ds_inv_meq[g]
        vi = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
        if vi > node_cap[i]:
            vi = node_cap[i]
        out_vb[i] = vi
        vb_next = vi
    out_vb[n] = out_vb[0]


@njit(cache=True)
def traction_pass(ds, road, p, cla_tab, cda_tab, torque_tab, total_ratios, meq_tab, extra_force,
                  vb, v_start, join_clamped,
                  out_v, out_gear, out_fx, out_favail, out_resist, out_mode, out_clamped):
    """Forward traction pass merged with the braking envelope.

    Runs from node 0 at ``v_start`` [m/s]. When ``join_clamped`` is given
    (length N+1, from an earlier pass), it stops at the first node where both
    this pass and that one sit on the envelope, since from there they are the
    same; pass an empty array to run the whole lap.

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
    v = v_start if v_start < vb[0] else vb[0]
    if v < MIN_SPEED:
        v = MIN_SPEED
    out_v[0] = v
    out_clamped[0] = 1 if v >= vb[0] else 0
    fresh = True
    g = 0
    timer = 0.0
    check_join = join_clamped.shape[0] == n + 1
    two_ds = 2.0 * ds
    gains = transfer_gains(p, meq_tab)
    for i in range(n):
        fy, nb, fz, fd, fr, fg = _forces(v, road, i, p, cla_tab, cda_tab)
        resist = fd + fr + fg
        vcap = vb[i + 1]
        # quick test: if even coasting overshoots the envelope, this segment brakes
        gb = braking_gear(v, total_ratios, radius, down) if fresh else g
        v2_coast = v * v - two_ds * resist / meq_tab[gb]
        if fresh and v2_coast >= vcap * vcap:
            g = gb
            meq = meq_tab[g]
            fx = meq * (vcap * vcap - v * v) / two_ds + resist
            out_v[i + 1] = vcap
            out_gear[i] = g
            out_fx[i] = fx
            out_favail[i] = 0.0
            out_resist[i] = resist
            out_mode[i] = L.MODE_BRAKING if fx < 0.0 else L.MODE_COAST
            out_clamped[i + 1] = 1
            v = vcap
            if check_join and join_clamped[i + 1] == 1:
                return i + 1
            continue
        if fresh:
            g = best_gear(v, total_ratios, radius, rev, launch, eta, w0, dw, torque_tab)
            timer = 0.0
        meq = meq_tab[g]
        w = clutch_engine_speed(v, total_ratios[g], radius, launch, g == 0)
        if w >= rev:
            favail = 0.0
        else:
            favail = tractive_force(full_load_torque(w, w0, dw, torque_tab), total_ratios[g], eta,
                                    radius)
        if timer > 0.0:
            dt_est = ds / v
            favail *= 1.0 - timer / dt_est if timer < dt_est else 0.0
        fgrip = traction_force_limit(fy, nb, fz, p, gains[g], resist)
        ftrac = favail + extra_force[i]
        fx = ftrac if ftrac < fgrip else fgrip
        v2 = v * v + two_ds * (fx - resist) / meq
        vn = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
        mode = L.MODE_TRACTION
        if vn >= vcap:
            vn = vcap
            fx = meq * (vn * vn - v * v) / two_ds + resist
            if fx < 0.0:
                g = braking_gear(v, total_ratios, radius, down)
                meq = meq_tab[g]
                fx = meq * (vn * vn - v * v) / two_ds + resist
                mode = L.MODE_BRAKING
            out_clamped[i + 1] = 1
            fresh = True
        else:
            out_clamped[i + 1] = 0
            fresh = False
            if fx <= 0.0:
                mode = L.MODE_COAST
        out_v[i + 1] = vn
        out_gear[i] = g
        out_fx[i] = fx
        out_favail[i] = favail
        out_resist[i] = resist
        out_mode[i] = mode
        if not fresh:
            if timer > 0.0:
                timer -= two_ds / (v + vn)
                if timer < 0.0:
                    timer = 0.0
            if timer <= 0.0:
                wn = vn * total_ratios[g] / radius
                if wn >= up and g < ng - 1:
                    g += 1
                    timer = p[L.SHIFT_TIME]
                elif wn < down and g > 0:
                    g -= 1
                    timer = p[L.SHIFT_TIME]
        v = vn
        if check_join and fresh and join_clamped[i + 1] == 1:
            return i + 1
    return n


@njit(cache=True)
def simulate_lap_kernel(ds, road, p, cla_tab, cda_tab, torque_tab, total_ratios, meq_tab,
                        extra_force, standing_start,
                        out_v, out_gear, out_fx, out_favail, out_resist, out_mode,
                        out_segment_limit, out_vb, work_clamped):
    """Run the lap passes and fill the merged lap's node speeds and segment forces.

    Parameters
    ----------
    ds : float
        Segment length [m].
    road : ndarray, shape (5, N)
        Road factors from :func:`road_factor_array`.
    p : ndarray
        Parameter vector, see :mod:`hybridlap.solver.layout`.
    cla_tab, cda_tab : ndarray
        C_L A and C_D A on the aero speed grid [m²].
    torque_tab : ndarray
        Full-load engine torque on the engine speed grid [N·m].
    total_ratios, meq_tab : ndarray, shape (n_gears,)
        Overall ratio [-] and equivalent mass [kg] per gear.
    extra_force : ndarray, shape (N,)
        Extra traction force per segment [N] (KERS), zeros for none.
    standing_start : bool
        Return the standing lap instead of the flying lap.
    out_* : ndarray
        Filled in place: node speed (N+1) [m/s]; per segment gear, tyre
        longitudinal force [N] (> 0 traction, < 0 braking), available engine
        force [N], resistance [N], mode; cornering limit [m/s]; braking
        envelope (N+1) [m/s].
    work_clamped : ndarray of int8, shape (2, N+1)
        Scratch space.

    Returns
    -------
    int
        Number of flying passes run (0 for a standing lap).
    """
    n = road.shape[1]
    node_cap = np.empty(n + 1)
    cornering_limits(road, p, cla_tab, out_segment_limit, node_cap)
    braking_envelope(ds, road, p, cla_tab, cda_tab, total_ratios, meq_tab, node_cap, out_vb)
    no_join = np.empty(0, dtype=np.int8)
    stand = work_clamped[0]
    traction_pass(ds, road, p, cla_tab, cda_tab, torque_tab, total_ratios, meq_tab, extra_force,
                  out_vb, 0.0, no_join, out_v, out_gear, out_fx, out_favail, out_resist,
                  out_mode, stand)
    if standing_start:
        return 0
    fly = work_clamped[1]
    passes = 0
    for _ in range(200):
        v0 = out_v[n]
        passes += 1
        traction_pass(ds, road, p, cla_tab, cda_tab, torque_tab, total_ratios, meq_tab,
                      extra_force, out_vb, v0, stand, out_v, out_gear, out_fx, out_favail,
                      out_resist, out_mode, fly)
        if abs(out_v[n] - out_v[0]) <= 1e-9 * (1.0 + out_v[0]):
            break
        for j in range(n + 1):
            stand[j] = fly[j]
    return passes


@njit(cache=True)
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
        flow = fuel_mass_flow(w, torque, p[L.FUEL_W0], p[L.FUEL_DW], p[L.FUEL_T0], p[L.FUEL_DT],
                              fuel_tab)
        out_fuel_flow[i] = flow
        lap_time += dt
        fuel += flow * dt
    return lap_time, fuel


__all__ = ["simulate_lap_kernel", "lap_channels", "max_cornering_speed", "cornering_margin",
           "braking_force_limit", "traction_force_limit", "road_factor_array", "GRAVITY"]
