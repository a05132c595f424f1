"""The braking limit of a segment and the reverse braking lap (pass 1 of the lap).

From the node of lowest cornering speed, backwards around the whole loop, the
car brakes as hard as its brake system lets it with each axle inside its own
friction ellipse (:func:`braking_force_limit`: the brake balance, engine
braking on the rear, the load transfer of the deceleration, each tyre at its
own load), plus drag, rolling resistance and gradient. This gives the
braking envelope, periodic by construction. Each braking segment is split at
the downshift speeds, each part with its gear's equivalent mass (Eq. 6 of
SAE 2008-01-2964), so that the envelope moves smoothly with the car's mass.
"""

from __future__ import annotations

import math

from numba import njit

from ..models import KERNEL
from ..models.interp import interp_uniform
from ..models.powertrain import braking_gear
from .forces import FRONT, MIN_SPEED, REAR, axle_load, lateral_grip, segment_forces, weight_share
from .records import STATUS_NOT_CONVERGED
from .traction import rear_traction_excess

NEWTON_STEPS = 20
"""Newton steps of the brake system's roots before they halve their bracket."""
MAX_ROOT_STEPS = 120
"""Steps of a root at most (Newton, then bisection to 1e-12 of the force)."""


@njit(**KERNEL)
def axle_braking_grip(car, axle, n, fy):
    """Braking grip of one axle [N] at load ``n`` [N] while the car carries the
    lateral force ``fy`` [N], and its derivative in the load [-].

    The axle's ellipse: X = (μ_b / μ_y) sqrt(Y² − (w F_y)²), Y its lateral
    grip (:func:`hybridlap.solver.forces.lateral_grip`), w its weight share.
    """
    y, dy = lateral_grip(car, axle, n, fy)
    fya = weight_share(car, axle) * fy
    r = y * y - fya * fya
    if r <= 0.0:
        return 0.0, 0.0
    root = math.sqrt(r)
    k = car.brake_to_lateral[axle]
    return k * root, k * y * dy / root


@njit(**KERNEL)
def braking_capacities(fy, nb, fz, car, g, brake_force, resist):
    """Braking grip of the front and the rear axle [N] while the tyres brake with
    ``brake_force`` [N] against ``resist`` [N] in gear ``g``.

    The deceleration moves load forward: ΔN = B (F_b + R), B the gear's
    load-transfer gain (:func:`hybridlap.models.loads.load_transfer_gain`).
    ``fy, nb, fz`` as in :func:`hybridlap.solver.forces.segment_forces`.
    """
    dn = car.transfer_gain[g] * (brake_force + resist)
    xf, _ = axle_braking_grip(car, FRONT, axle_load(nb, fz, car, FRONT) + dn, fy)
    xr, _ = axle_braking_grip(car, REAR, axle_load(nb, fz, car, REAR) - dn, fy)
    return xf, xr


@njit(**KERNEL)
def brake_system_excess(f, beta, e, bbw, nf0, nr0, c, resist, fy, car):
    """How far a tyre braking force ``f`` [N] is beyond what the brake system gives,
    and its derivative in ``f`` [-].

    Φ(F) = max_k (F − G_k(F)) over the brake system's conditions
    (:func:`braking_force_limit`): G = X_f / β + e (front-limited), X_f + X_r
    (both axles at their limit; not with brake-by-wire) and X_r / (1 − β)
    (rear-limited), the axles' braking grips X at the loads N_f = N_f0 + c (F + R),
    N_r = N_r0 − c (F + R). Each term grows with F, so Φ does, and the largest F
    with Φ(F) ≤ 0 meets every condition with one of them tight.
    """
    d = c * (f + resist)
    xf, dxf = axle_braking_grip(car, FRONT, nf0 + d, fy)
    xr, dxr = axle_braking_grip(car, REAR, nr0 - d, fy)
    phi = f - (xf / beta + e)
    dphi = 1.0 - c * dxf / beta
    p3 = f - xr / (1.0 - beta)
    if p3 > phi:
        phi = p3
        dphi = 1.0 + c * dxr / (1.0 - beta)
    if not bbw:
        p2 = f - (xf + xr)
        if p2 > phi:
            phi = p2
            dphi = 1.0 - c * (dxf - dxr)
    return phi, dphi


@njit(**KERNEL)
def brake_system_root(beta, e, bbw, guess, nf0, nr0, c, resist, fy, car):
    """Largest tyre braking force F [N] with :func:`brake_system_excess` Φ(F) ≤ 0.

    Newton from ``guess`` [N] (the last segment's force: the root moves little
    from one segment to the next), kept inside a bracket of the root; a step
    that leaves the bracket, or that does not halve |Φ| once the root is
    bracketed (a kink where an axle's grip runs out, or where the tight
    condition changes), is replaced by a false-position step on the bracket
    (Illinois), or by halving it. To 1e-12 of the
    force, in at most :data:`MAX_ROOT_STEPS` steps.

    Returns
    -------
    float
        F [N] (NaN when the iteration did not converge).
    """
    lo = 0.0
    phi_lo = math.nan        # Φ at lo, once evaluated
    hi = math.inf
    phi_hi = math.nan
    side = 0                 # which end the last step replaced: -1 lo, +1 hi
    f = guess if guess > 0.0 else 0.0
    last = math.inf
    for k in range(MAX_ROOT_STEPS):
        phi, dphi = brake_system_excess(f, beta, e, bbw, nf0, nr0, c, resist, fy, car)
        if phi <= 0.0:
            lo = f
            phi_lo = phi
            if side < 0:
                phi_hi *= 0.5      # Illinois: the same end twice, so weigh the other less
            side = -1
        else:
            hi = f
            phi_hi = phi
            if side > 0:
                phi_lo *= 0.5
            side = 1
        if hi - lo <= 1e-12 * (1.0 + lo) or phi == 0.0:
            return lo     # (Φ = 0 exactly: no grip left at the cornering limit, F = 0)
        newton = dphi > 0.0 and k < NEWTON_STEPS and not (
            hi < math.inf and abs(phi) > 0.5 * last)
        f_new = f - phi / dphi if newton else math.nan
        if not lo < f_new < hi:
            if hi < math.inf:
                # false position on the bracket (Illinois), halving if that fails
                f_new = lo - phi_lo * (hi - lo) / (phi_hi - phi_lo)
                if not lo < f_new < hi:
                    f_new = 0.5 * (lo + hi)
            else:
                f_new = 2.0 * f + 1000.0
        if abs(f_new - f) <= 1e-12 * (1.0 + f):
            return f_new
        last = abs(phi)
        f = f_new
    return math.nan


@njit(**KERNEL)
def braking_force_limit(fy, nb, fz, resist, engine, g, car, guess):
    """Largest tyre braking force [N] the brake system gives, each axle in its ellipse.

    Without brake-by-wire the friction brakes split F_fr by the balance β and
    engine braking E' ≤ E (``engine`` [N], the closed-throttle torque; the
    engine's overrun control gives less where the rear has no room) acts on
    the rear: F = F_fr + E' with β F_fr ≤ X_f and (1 − β) F_fr + E' ≤ X_r. The
    largest F meets F ≤ X_f / β + E (front-limited), F ≤ X_f + X_r (both
    axles at their limit) and F ≤ X_r / (1 − β) (rear-limited with no engine
    braking), all with the load transfer of F; it is the root of the largest
    excess over the three (:func:`brake_system_root`). With brake-by-wire the
    balance holds the whole force: F ≤ X_f / β and F ≤ X_r / (1 − β).

    Parameters
    ----------
    fy, nb, fz : float
        Lateral demand, body load and downforce of
        :func:`hybridlap.solver.forces.segment_forces` [N].
    resist : float
        Drag, rolling resistance and gradient force [N].
    engine : float
        Engine braking at the wheels in gear ``g`` [N].
    g : int
        Braking gear (its load-transfer gain).
    car : CarRecord
    guess : float
        A starting force [N] (the last segment's), or ≤ 0.

    Returns
    -------
    float
        The force [N] (NaN when the iteration did not converge).
    """
    bbw = car.brake_by_wire
    e = 0.0 if bbw else engine
    return brake_system_root(car.brake_front, e, bbw, guess, axle_load(nb, fz, car, FRONT),
                             axle_load(nb, fz, car, REAR), car.transfer_gain[g], resist, fy,
                             car)


@njit(**KERNEL)
def braking_v2(v, force, ds, car):
    """Squared speed [m²/s²] at the start of a braking segment of length ``ds`` [m]
    that ends at ``v`` [m/s] under a total retarding ``force`` [N].

    At constant force v² is linear in distance; the driver shifts down where
    the engine reaches the downshift speed, so the segment is split at each
    gear's boundary speed and each part uses its gear's equivalent mass.
    """
    total_ratios = car.total_ratios
    meq_tab = car.equivalent_mass
    inv_meq = car.inverse_equivalent_mass
    g = braking_gear(v, car.braking_road_speed)
    lo = v * v
    left = ds
    ng = total_ratios.shape[0]
    while True:
        v2 = lo + 2.0 * left * force * inv_meq[g]
        if g == ng - 1 or force <= 0.0:
            return v2
        b = car.braking_road_speed[g + 1]       # gear g + 1 holds above this speed
        if v2 <= b * b:
            return v2
        left -= (b * b - lo) * meq_tab[g] / (2.0 * force)
        lo = b * b
        g += 1


@njit(**KERNEL)
def braking_meq(v_lo, v_hi, car):
    """Equivalent mass [kg] of a braking segment from ``v_hi`` down to ``v_lo``
    [m/s]: each braking gear's mass weighted by its share of the drop in v²
    (as :func:`braking_v2` integrates it)."""
    total_ratios = car.total_ratios
    meq_tab = car.equivalent_mass
    g = braking_gear(v_lo, car.braking_road_speed)
    span = v_hi * v_hi - v_lo * v_lo
    if span <= 0.0:
        return meq_tab[g]
    ng = total_ratios.shape[0]
    lo = v_lo * v_lo
    acc = 0.0
    while True:
        top = v_hi * v_hi
        if g < ng - 1:
            b = car.braking_road_speed[g + 1]
            if b * b < top:
                top = b * b
        acc += (top - lo) * meq_tab[g]
        if top >= v_hi * v_hi:
            return acc / span
        lo = top
        g += 1


@njit(**KERNEL)
def can_slow(v, v_next, track, i, car):
    """Whether the car, entering segment ``i`` at ``v`` [m/s], can slow to ``v_next``
    [m/s] with less drive than the resistances, its rear inside its ellipse.

    Following a tightening corner's limit down, the tyres drive with less than
    the resistances; the little load that moves forward leaves the driven rear
    less grip, and at the cornering limit it may then not carry its lateral
    share. (Braking harder is a braking segment, which the braking limit
    checks; coasting with less is the same question at zero drive.)
    """
    fy, nb, fz, fd, fr, fg = segment_forces(v, track, i, car)
    resist = fd + fr + fg
    # the gear is the forward pass's to choose: take the heaviest equivalent mass (the
    # least drive) and the largest load transfer (the most unloading), so that the
    # answer holds in any gear
    f = car.equivalent_mass[0] * (v_next * v_next - v * v) * (0.5 * track.inverse_segment_length) \
        + resist
    if not f < resist:
        return True
    if f < 0.0:
        f = 0.0
    b = car.transfer_gain[car.transfer_gain.shape[0] - 1]
    a = axle_load(nb, fz, car, REAR) - b * resist
    h, _ = rear_traction_excess(f, a, b, fy, weight_share(car, REAR) * fy, car)
    return h >= 0.0


@njit(**KERNEL)
def slowing_speed(v_hi, v_next, track, i, car):
    """The largest speed [m/s] between ``v_next`` and ``v_hi`` from which the car can
    slow to ``v_next`` over segment ``i`` (:func:`can_slow`), by bisection."""
    lo = v_next
    hi = v_hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if can_slow(mid, v_next, track, i, car):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return lo


@njit(**KERNEL)
def flag(status, code, i):
    """Record ``code`` (STATUS_*) met at segment ``i`` in ``status`` (2,), unless one
    was met before."""
    if status[0] == 0:
        status[0] = code
        status[1] = i


@njit(**KERNEL)
def braking_envelope(track, car, env):
    """The reverse braking lap: fill ``env.speed`` (N+1), the periodic braking
    envelope on the nodes [m/s], from the node caps ``env.node_cap``.

    ``env.eval_speed`` receives, per segment, the speed at which its braking
    forces were evaluated [m/s]: the mid speed of the segment extrapolated
    from the last step (second order where the braking is smooth, plain
    explicit after a cap); ``env.lateral_force``, ``body_load``, ``downforce``,
    ``resistance`` the loads there, and ``gear`` the braking gear at the
    segment's end (its lower speed: a car that joins the envelope inside the
    segment, below the envelope's entry speed, can always be in it), which
    the forward pass reuses where it brakes on the envelope.
    """
    node_cap = env.node_cap
    out_vb = env.speed
    out_eval = env.eval_speed
    n = track.normal_gravity.shape[0]
    ds = track.segment_length
    k = 0
    for i in range(n):
        if node_cap[i] < node_cap[k]:
            k = i
    vb_next = node_cap[k]
    out_vb[k] = vb_next
    dv_prev = 0.0
    fb = 0.0
    for step in range(1, n + 1):
        i = k - step          # segment i runs from node i to node i+1
        if i < 0:
            i += n
        v = vb_next
        ve = v + 0.5 * dv_prev
        fy, nb, fz, fd, fr, fg = segment_forces(ve, track, i, car)
        g = braking_gear(v, car.braking_road_speed)      # the gear at the segment's end
        resist = fd + fr + fg
        out_eval[i] = ve
        env.lateral_force[i] = fy
        env.body_load[i] = nb
        env.downforce[i] = fz
        env.resistance[i] = resist
        env.gear[i] = g
        if v >= node_cap[i] and resist > 0.0:
            # the resistances alone slow the car onto the cap from the node after (a
            # straight at the speed bound, or a corner whose limit does not fall
            # backwards): the cap holds, whatever the brakes could give
            out_vb[i] = node_cap[i]
            vb_next = node_cap[i]
            dv_prev = 0.0
            continue
        fb = braking_force_limit(fy, nb, fz, resist, engine_brake_force(ve, g, car), g, car, fb)
        if fb != fb:
            flag(env.status, STATUS_NOT_CONVERGED, i)
            fb = 0.0
        v2 = braking_v2(v, fb + resist, ds, car)
        vi = math.sqrt(v2) if v2 > MIN_SPEED * MIN_SPEED else MIN_SPEED
        capped = vi > node_cap[i]
        if capped:
            vi = node_cap[i]
        if vi > v and not can_slow(vi, v, track, i, car):
            vi = slowing_speed(vi, v, track, i, car)
            capped = True
        dv_prev = 0.0 if capped else vi - v
        out_vb[i] = vi
        vb_next = vi
    out_vb[n] = out_vb[0]


@njit(**KERNEL)
def engine_brake_force(v, g, car):
    """Closed-throttle engine braking at the wheels [N] in gear ``g`` at ``v`` [m/s].

    T_e(ω) τ / (R η): the driveline losses add to the engine's own drag.
    """
    ratio = car.total_ratios[g]
    w = v * ratio * car.inverse_wheel_radius
    torque = interp_uniform(w, car.engine_origin, car.engine_inverse_step, car.braking_torque)
    return torque * ratio / (car.wheel_radius * car.driveline_efficiency)
