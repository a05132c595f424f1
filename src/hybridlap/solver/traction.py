"""The traction limit of a segment and the steps of a driving segment.

Traction comes from the driven rear axle, whose load grows with the traction
force itself (longitudinal load transfer N = A + B F), each rear tyre at its
own load after the lateral load transfer; the front axle must keep its
lateral grip as load moves rearwards. The engine gives its full-load force
in the gear the paper's rule picks (the best gear of each traction zone, then
upshifts at the upshift speed), and an upshift cuts the torque for the shift
time. SI units.
"""

from __future__ import annotations

import math

from numba import njit

from ..models import KERNEL, STEP
from ..models.powertrain import best_gear, clutch_engine_speed, full_load_torque, tractive_force
from ..models.tyre import axle_load_for_grip, driven_axle_traction_limit
from .forces import FRONT, MIN_SPEED, REAR, axle_load, lateral_grip


@njit(**KERNEL)
def rear_traction_excess(f, a, b, fy, fyr, car):
    """h(F) = κ sqrt(Y_r(N)² − F_yr²) − F and dh/dF, with N = A + B F [N, -].

    Y_r is the rear axle's lateral grip at its load N with the lateral load
    transfer of ``fy`` [N] (:func:`hybridlap.solver.forces.lateral_grip`), κ =
    μ_x / μ_y of the rear tyres; h is NaN where the axle has no longitudinal
    grip left (Y_r ≤ F_yr)."""
    psi, dpsi = lateral_grip(car, REAR, a + b * f, fy)
    q = psi * psi - fyr * fyr
    if q <= 0.0:
        return math.nan, 0.0
    root = math.sqrt(q)
    kappa = car.traction_to_lateral
    return kappa * root - f, kappa * psi * dpsi * b / root - 1.0


@njit(**KERNEL)
def rear_traction_root(a, b, fy, fyr, nr0, car):
    """Largest traction force the rear axle can give, with load transfer [N].

    Solves F = κ sqrt(Y_r(N)² − F_yr²) with N = A + B F (longitudinal load
    transfer) and each rear tyre at its own load (lateral load transfer of the
    car's lateral force ``fy``). Start: the closed-form root with the grip's
    ratio to the load taken at the steady load
    (:func:`hybridlap.models.tyre.driven_axle_traction_limit`); then Newton
    steps, kept inside a bracket of the root and halving it where a step
    leaves it (and after 20 steps), until the step or the bracket is below
    1e-12 of the force (at most 120 steps).

    Parameters
    ----------
    a : float
        A, the rear load at zero net longitudinal force [N].
    b : float
        B, the load-transfer gain [-].
    fy, fyr : float
        Lateral force of the car and its rear axle's share [N].
    nr0 : float
        Rear load in steady motion [N].
    car : CarRecord

    Returns
    -------
    float
        The force [N] (≥ 0); NaN when the iteration did not converge.
    """
    psi0, _ = lateral_grip(car, REAR, nr0, fy)
    if psi0 <= 0.0:
        return 0.0
    muy = psi0 / nr0
    kappa = car.traction_to_lateral
    f = driven_axle_traction_limit(kappa * muy, muy, a, b, fyr)
    # a force the axle can give: none, or else the one that holds the speed (with no
    # net force there is no transfer, so where the speed is within the cornering
    # limit the rear still has grip); the root is the largest force above it
    lo = 0.0
    h0, _ = rear_traction_excess(0.0, a, b, fy, fyr, car)
    if not h0 >= 0.0:
        steady = (nr0 - a) / b if b > 0.0 else 0.0
        hs, _ = rear_traction_excess(steady, a, b, fy, fyr, car)
        if not (steady > 0.0 and hs >= -1e-9 * (1.0 + steady)):
            return 0.0      # no longitudinal grip left
        if hs <= 0.0:
            return steady   # the speed is the one the rear can hold, to rounding
        lo = steady
        h0 = hs
    hi = math.inf
    if not f > lo:
        f = lo + 0.5 * h0 if h0 > 0.0 else lo
    for k in range(120):
        h, dh = rear_traction_excess(f, a, b, fy, fyr, car)
        if h >= 0.0:
            lo = f
        else:
            hi = f
        if hi - lo <= 1e-12 * (1.0 + lo):
            return lo
        if h == h and dh < 0.0 and k < 20:
            step = h / dh
            f_new = f - step
        else:
            f_new = math.nan
        if not lo < f_new < hi:
            f_new = 0.5 * (lo + hi) if hi < math.inf else 2.0 * f + 1.0
        if abs(f_new - f) <= 1e-12 * (1.0 + f):
            return f_new if f_new > 0.0 else 0.0
        f = f_new
    return math.nan


@njit(**KERNEL)
def traction_force(demand, fy, nb, fz, car, g, resist):
    """The traction force the tyres let the car use for a ``demand`` [N].

    When the demand fits the driven rear axle's friction ellipse at its
    transferred load it is returned as it is; otherwise the largest force that
    fits (:func:`rear_traction_root`). The front axle must also keep its
    lateral grip as load moves rearwards: its load may not fall below the
    least load whose grip holds its share of the lateral force
    (:func:`hybridlap.models.tyre.axle_load_for_grip`).

    Parameters
    ----------
    demand : float
        Engine (and KERS) force offered [N].
    fy, nb, fz : float
        Lateral demand, body load and downforce of
        :func:`hybridlap.solver.forces.segment_forces` [N].
    car : CarRecord
    g : int
        The gear: its load-transfer gain B of
        :func:`hybridlap.models.loads.load_transfer_gain` [-].
    resist : float
        Drag, rolling resistance and gradient force [N].

    Returns
    -------
    float
        The force [N]; NaN when the traction limit's iteration did not converge.
    """
    wf = car.front_weight
    nr0 = axle_load(nb, fz, car, REAR)
    b = car.transfer_gain[g]
    a = nr0 - b * resist
    fyr = (1.0 - wf) * fy
    fx = demand
    n = a + b * demand
    psi, _ = lateral_grip(car, REAR, n, fy)
    q = psi * psi - fyr * fyr
    kappa = car.traction_to_lateral
    if not math.isfinite(demand) or q < 0.0 or kappa * kappa * q < demand * demand:
        limit = rear_traction_root(a, b, fy, fyr, nr0, car)
        if not limit >= fx:
            fx = limit
    if b > 0.0:
        nf0 = axle_load(nb, fz, car, FRONT)
        need = axle_load_for_grip(car.mu_lateral[FRONT], car.load_sensitivity[FRONT],
                                  car.inverse_nominal_load[FRONT],
                                  car.roll_transfer[FRONT] * abs(fy), wf * abs(fy))
        fx_front = resist + (nf0 - need) * car.inverse_transfer_gain[g]
        if fx_front < fx:
            fx = fx_front if fx_front > 0.0 else 0.0
    return fx


@njit(**KERNEL)
def full_load_force(v, ve, g, car):
    """Full-load tractive force in gear ``g`` [N] over a segment entered at ``v``
    and evaluated at ``ve`` [m/s]; zero when the engine is beyond its rev limit at
    ``v`` (at the limit the limiter holds it there: :func:`rev_limited`)."""
    inv_r = car.inverse_wheel_radius
    rev = car.rev_limit
    ratio = car.total_ratios[g]
    w = clutch_engine_speed(v, ratio, inv_r, car.launch_speed, g == 0)
    if w > rev * (1.0 + 1e-12):
        return 0.0
    we = clutch_engine_speed(ve, ratio, inv_r, car.launch_speed, g == 0)
    return tractive_force(full_load_torque(we if we < rev else rev, car.engine_origin,
                                           car.engine_inverse_step, car.full_load_torque),
                          ratio, car.driveline_efficiency, inv_r)


@njit(**STEP)
def zone_gear(v, g, timer, driving, hold, car):
    """The gear of a segment entered on the braking envelope, and the shift timer [s].

    On the envelope the gear is picked afresh (the paper's best gear of each
    traction zone, :func:`hybridlap.models.powertrain.best_gear`); an upshift
    while driving still cuts the torque for the shift time, which costs time
    only where the cut car falls below the envelope. A car about to brake
    again (``hold``: between two braking segments on a corner's limit) keeps a
    lower gear it is in rather than shift up for a segment.
    """
    g_best = best_gear(v, car.total_ratios, car.inverse_wheel_radius, car.rev_limit,
                       car.upshift_speed,
                       car.launch_speed, car.driveline_efficiency, car.engine_origin,
                       car.engine_inverse_step, car.full_load_torque)
    if hold and g_best > g:
        return g, timer
    if not driving:
        timer = 0.0
    elif g_best > g and timer <= 0.0:
        timer = car.shift_time
    return g_best, timer


@njit(**KERNEL)
def torque_cut(tyre_force, extra, kforce, cut, engine_side, gap_kers, gap_cap):
    """A shift's torque cut over the share ``cut`` [-] of a segment (or of its
    part after the shift point).

    The engine's share of ``tyre_force`` [N] (what is left after ``extra`` and
    the KERS force ``kforce`` [N]) is removed over the cut; a KERS on the
    engine side of the gearbox (``engine_side``, E1) loses its force there
    too; a KERS that may fill the cut (``gap_kers`` [N], its force over the
    cut, at most ``gap_cap`` [N] as a segment mean) gives back what it can.

    Returns
    -------
    (float, float, float)
        Tyre force [N], KERS force [N], and the engine force removed [N].
    """
    fe = tyre_force - extra - kforce
    engine = fe * cut if fe > 0.0 else 0.0
    removed = engine
    if engine_side and kforce > 0.0:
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


@njit(**KERNEL)
def rev_limited(v, vn, fx, resist, meq, g, held, car, ds):
    """The tyre force [N] and exit speed [m/s] of a top-gear segment whose engine would
    pass its rev limit.

    The limiter holds the engine at the limit: the force falls to what reaches the
    limit's road speed v_rev at the segment's end, F = R + m_eq (v_rev² − v²) / (2 ds)
    (the resistances ``resist`` [N] at the limit), instead of full load up to the
    limit and a cut after it, which would make the speed saw from segment to segment.
    Below the top gear the car shifts up before the limit, unless it keeps its gear
    before a braking point (``held``); elsewhere and below v_rev ``fx`` and ``vn``
    are returned as they are.
    """
    if g < car.total_ratios.shape[0] - 1 and not held:
        return fx, vn
    v_rev = car.rev_limit / (car.total_ratios[g] * car.inverse_wheel_radius)
    if not vn > v_rev or v > v_rev * (1.0 + 1e-12):
        return fx, vn
    hold = resist + meq * (v_rev * v_rev - v * v) / (2.0 * ds)
    if hold < fx:
        return hold, v_rev
    return fx, vn


@njit(**KERNEL)
def speed_after(v, force, inverse_meq, two_ds):
    """Node speed [m/s] after a segment of length ds (``two_ds`` = 2 ds [m]) entered at
    ``v`` [m/s] under a net ``force`` [N] on the equivalent mass m_eq
    (``inverse_meq`` = 1 / m_eq [1/kg]), floored at the kernels' minimum speed."""
    v2 = v * v + two_ds * force * inverse_meq
    return math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED


@njit(**STEP)
def upshift_split(v, vn, ve_forces, g, extra, kforce, favail, p_seg, engine_side, gap_kers,
                  gap_cap, car, ds):
    """Split a driving segment at the point where the engine reaches the upshift speed.

    Up to that point the car drives in gear g; from it, in gear g + 1 with the
    torque cut for the shift time t_s, treated as a cut carried into the next
    segment is (the cut's share of the rest of the segment from its entry
    speed), so that the lap does not jump when the shift point crosses a
    segment boundary. The second part keeps the segment's loads and
    resistance (``ve_forces`` = (fy, nb, fz, resist) [N], evaluated at the
    segment's speed); the engine's force is taken at the shift point.

    Parameters
    ----------
    v, vn : float
        Entry speed and the exit speed without the split [m/s].
    g : int
        Gear before the shift.
    extra, kforce, favail : float
        Extra force, KERS force and full-load engine force of the segment [N].
    p_seg : float
        KERS power the segment was sized for [W] (inf without KERS).
    engine_side, gap_kers, gap_cap
        As in :func:`torque_cut`.

    Returns
    -------
    (bool, float, float, float, float, float)
        Whether the segment shifts, and then its exit speed [m/s], the tyre
        force that gives its speed change in gear g [N], the mean KERS and
        full-load engine forces [N] and the shift timer left for the next
        segment [s].
    """
    v_up = car.upshift_road_speed[g]
    if not v < v_up <= vn:
        return False, vn, 0.0, kforce, favail, 0.0
    fy, nb, fz, resist = ve_forces
    two_ds = 2.0 * ds
    meq = car.equivalent_mass[g]
    inv_meq_up = car.inverse_equivalent_mass[g + 1]
    frac = (v_up * v_up - v * v) / (vn * vn - v * v)
    d2 = ds * (1.0 - frac)
    t2 = d2 / v_up
    shift = car.shift_time
    cut = shift / t2 if t2 > shift else 1.0
    fav2 = full_load_force(v_up, v_up, g + 1, car)
    k2 = kforce
    fx2 = traction_force(fav2 + extra + k2, fy, nb, fz, car, g + 1, resist)
    if k2 > fx2:
        k2 = fx2 if fx2 > 0.0 else 0.0
    fx2, k2, engine = torque_cut(fx2, extra, k2, cut, engine_side, gap_kers, gap_cap)
    fav2 -= engine
    vn = speed_after(v_up, fx2 - resist, inv_meq_up, 2.0 * d2)
    k_mean = frac * kforce + (1.0 - frac) * k2
    if k_mean > 0.0 and k_mean * (v + vn) > 2.0 * p_seg and frac < 1.0:
        # the higher gear's lighter driveline sped the car past the speed the KERS
        # power was sized for: less KERS after the shift point
        cut_k = (k_mean - 2.0 * p_seg / (v + vn)) / (1.0 - frac)
        if cut_k > k2:
            cut_k = k2
        k2 -= cut_k
        fx2 -= cut_k
        vn = speed_after(v_up, fx2 - resist, inv_meq_up, 2.0 * d2)
    # the segment's record: distance-weighted means of the two parts, and the tyre
    # force that gives its speed change in gear g (as recorded)
    kforce = frac * kforce + (1.0 - frac) * k2
    favail = frac * favail + (1.0 - frac) * fav2
    fx = meq * (vn * vn - v * v) / two_ds + resist
    if fx - extra - kforce > favail:
        favail = fx - extra - kforce
    timer_next = shift - t2 if t2 < shift else 0.0
    return True, vn, fx, kforce, favail, timer_next
