"""The passes that sweep the lap (numba, typed records, SI units).

Method (SAE 2008-01-2964, "Formula 1 lap time simulator")
---------------------------------------------------------
The lap is cut into ``N`` segments of length ``ds`` between ``N + 1`` nodes;
node ``N`` is node ``0`` again. Speeds live on nodes, forces on segments; each
segment runs at constant force, ``v[i+1]² = v[i]² + 2 a[i] ds``.

0. **Cornering limit** of every segment (:mod:`.cornering`).
1. **Reverse braking lap**: the periodic braking envelope (:mod:`.braking`).
2. **Standing lap**: :func:`forward_pass` from rest in first gear at full
   throttle, capped by the powertrain and the driven rear axle's grip
   (:mod:`.traction`), merged on the fly with the braking envelope: where the
   traction curve would cross the envelope it follows the envelope instead,
   so that the gear state, the shift lag and each traction zone's best gear
   follow the merged speed profile.
3. **Flying traction lap**: the same pass from the speed the standing lap
   ended with, until it rejoins the standing lap on the envelope, repeated
   until the lap ends at the speed it started with (:func:`merged_lap`).
4. **Merge**: the merged profile is the output; :mod:`.channels` derives time,
   accelerations, engine operating point and fuel from it.
5. **KERS lap** (:func:`kers_pass`): the forward pass again on the envelope
   of the merged lap, with the deployment plan's KERS force added in traction
   (:mod:`.kers_step`) and the harvest of the braking-system model in braking
   (:func:`hybridlap.models.kers.harvest`).

A lap without KERS passes ``kers=None``: numba compiles the passes for it
without any KERS code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..models import ALLOCATING, KERNEL, STEP
from ..models.kers import (POSITION_ENGINE, harvest, harvest_limit, mguh_book, mguh_power,
                           spin_down, store_harvest)
from ..models.powertrain import braking_gear, clutch_engine_speed
from .braking import braking_capacities, braking_envelope, braking_meq, engine_brake_force, flag
from .cornering import cornering_limits
from .forces import MIN_SPEED, segment_forces, straight_segment_forces, variable
from .kers_step import book_deployment, deploy_force, drive_harvest, harvest_efficiency
from .channels import harvest_range
from .records import (KMODE_BRAKING, KMODE_DEPLOY, KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST,
                      KMODE_NONE, MODE_BRAKING, MODE_COAST, MODE_TRACTION, STATUS_CANNOT_HOLD,
                      STATUS_OK, KersState, LapBuffers, PassStart)
from .traction import (full_load_force, rev_limited, speed_after, torque_cut, traction_force,
                       upshift_split, zone_gear)

MAX_FLYING_PASSES = 200
"""Flying passes before :func:`merged_lap` gives up closing the lap."""
MAX_KERS_PASSES = 50
"""KERS passes before :func:`kers_pass` gives up closing the lap."""


@njit(**KERNEL)
def braking_on_envelope(v, vn, i, track, car, env):
    """A segment that brakes from ``v`` onto the envelope speed ``vn`` [m/s].

    The forces are those the reverse braking lap evaluated (at its speed, so
    that the braking is exactly at the friction limit, kept in ``env``); the
    equivalent mass is that of the braking gears over the speed drop
    (:func:`braking_meq`).

    Returns
    -------
    (float, tuple, int, float, float)
        The evaluation speed [m/s], (fy, nb, fz, resist) [N], the braking gear,
        its equivalent mass [kg] and the tyre force [N] (< 0).
    """
    resist = env.resistance[i]
    meq = braking_meq(vn, v, car)
    fx = meq * (vn * vn - v * v) * (0.5 * track.inverse_segment_length) + resist
    forces = (env.lateral_force[i], env.body_load[i], env.downforce[i], resist)
    return env.eval_speed[i], forces, env.gear[i], meq, fx


@njit(**KERNEL)
def coast_or_brake(v, vcap, i, gb, ve, forces, track, car, env):
    """A segment entered on the envelope whose coasting already overshoots it.

    The car coasts (gear ``gb``) or brakes onto the envelope speed ``vcap``
    [m/s] at the segment's end; ``ve`` and ``forces`` = (fy, nb, fz, resist)
    [N] are the entry-speed evaluation, replaced by the braking lap's where it
    brakes.

    Returns
    -------
    (int, float, float, int, float, tuple)
        Gear, equivalent mass [kg], tyre force [N], mode, evaluation speed
        [m/s] and the forces.
    """
    resist = forces[3]
    meq = car.equivalent_mass[gb]
    fx = meq * (vcap * vcap - v * v) * (0.5 * track.inverse_segment_length) + resist
    if fx < 0.0:
        ve, forces, g, meq, fx = braking_on_envelope(v, vcap, i, track, car, env)
        return g, meq, fx, MODE_BRAKING, ve, forces
    return gb, meq, fx, MODE_COAST, ve, forces


@njit(**STEP)
def drive(v, ve, i, g, timer, fresh, driving, hold, forces, track, car, kers, plan, zone_left,
          state, floor):
    """A segment the car drives through: gear, engine, KERS, torque cut and upshift.

    On the envelope (``fresh``) the gear is picked afresh (:func:`zone_gear`);
    the engine gives its full-load force, less the rest of a shift's torque
    cut carried from the segment before (the cut's share of this segment, at
    its entry speed); KERS adds the plan's force (:func:`deploy_force`); the
    rear tyres cap the sum (:func:`traction_force`); an upshift inside the
    segment splits it (:func:`upshift_split`). Where the plan asks for a
    harvest (a negative request) in a segment without a shift or a torque
    cut, the machine takes the engine's force that the tyres leave unused
    (part-throttle harvesting) and then cuts the drive (super-clipping),
    :func:`drive_harvest`.

    ``state`` is (stored energy, released, recovered) [J] (unused without KERS);
    ``floor`` [W] the lowest MGU-K power at the wheels the C5.12 power-reduction limits
    allow in this segment (:func:`reduction_floor`; -inf without them): it raises the
    plan's request, and a harvest is held within the rules' ERS-K floor too.
    ``hold``: the car brakes within a shift time (:func:`upshift_held`), so it keeps
    its gear past the upshift speed, up to the rev limit.

    Returns
    -------
    tuple
        Gear, shift timer [s], equivalent mass [kg], engine speed [rad/s],
        full-load engine force [N], tyre force [N], KERS force [N] (< 0
        harvesting), exit speed [m/s], whether it upshifted, the shift timer
        carried into the next segment [s], the part-throttle share of a
        harvest [N] and whether the plan's request was clipped.
    """
    fy, nb, fz, resist = forces
    ds = track.segment_length
    two_ds = 2.0 * ds
    ng = car.total_ratios.shape[0]
    if fresh:
        g, timer = zone_gear(v, g, timer, driving, hold, car)
    meq = car.equivalent_mass[g]
    inv_meq = car.inverse_equivalent_mass[g]
    w = clutch_engine_speed(v, car.total_ratios[g], car.inverse_wheel_radius, car.launch_speed,
                            g == 0)
    favail = full_load_force(v, ve, g, car)
    share = 1.0
    if timer > 0.0:
        dt_est = ds / v
        share = 1.0 - timer / dt_est if timer < dt_est else 0.0
    extra = plan.extra_force[i]
    ftrac = favail + extra
    kforce = 0.0
    gap_kers = 0.0
    gap_cap = 0.0
    p_seg = math.inf
    engine_side = variable(False)
    request = 0.0
    spare = False
    if kers is not None:
        engine_side = kers.position == POSITION_ENGINE
        request = plan.request[i]
        if floor > request:
            request = floor
        if request < 0.0 and kers.rules.ers_power_floor > -math.inf:
            # the ERS-K's electrical power (at its DC bus: the wheels' times η_t η_e)
            # stays above the floor while it cuts the drive
            p_min = kers.rules.ers_power_floor / harvest_efficiency(v, g, w, car, kers, state[0])
            if p_min > request:
                request = p_min
        if request > 0.0:
            # no deployment where the engine alone already saturates the tyres, except
            # to fill the torque cut of an upshift (E1 cannot: the shift interrupts it)
            saturated = kers.skip_saturated and traction_force(
                ftrac, fy, nb, fz, car, g, resist) < ftrac
            if not saturated or ((timer > 0.0 or g < ng - 1) and not engine_side):
                kforce, gap_kers, gap_cap, p_seg = deploy_force(
                    v, g, w, ftrac, forces, meq, car, kers, request, zone_left, state[0],
                    state[1], saturated, ds)
            elif kers.harvest_spare:
                # the engine's force that the tyres do not take charges the store instead
                # (part-throttle harvesting), the drive uncut
                spare = True
                request = -math.inf
    fx = traction_force(ftrac + kforce, fy, nb, fz, car, g, resist)
    if kforce > fx:
        kforce = fx if fx > 0.0 else 0.0
    vn = speed_after(v, fx - resist, inv_meq, two_ds)
    if share < 1.0:
        fx, kforce, engine = torque_cut(fx, extra, kforce, 1.0 - share, engine_side, gap_kers,
                                        gap_cap)
        favail -= engine
        vn = speed_after(v, fx - resist, inv_meq, two_ds)
    fx, vn = rev_limited(v, vn, fx, resist, meq, g, hold, car, ds)
    if kforce > fx:
        kforce = fx if fx > 0.0 else 0.0
    shifted = False
    timer_next = 0.0
    if timer <= 0.0 and g < ng - 1 and not hold:
        shifted, vs, fs, ks, fav_s, timer_next = upshift_split(
            v, vn, forces, g, extra, kforce, favail, p_seg, engine_side, gap_kers, gap_cap, car,
            ds)
        if shifted:
            vn, fx, kforce, favail = vs, fs, ks, fav_s
    part = 0.0
    clipped = False
    if request > 0.0 and math.isfinite(request):
        clipped = kforce * (v + vn) < 2.0 * request * (1.0 - 1e-9)
    elif request < 0.0 and not shifted and share >= 1.0 and kers is not None:
        h, clipped = drive_harvest(v, vn, ve, g, w, request, car, kers, state[0], state[2], ds)
        if h > favail:
            h = favail                    # at most all of the engine's force: no braking
            clipped = True
        if h > 0.0:
            unused = ftrac - fx           # the engine's force that the tyres do not take
            if spare and h > unused:
                h = unused if unused > 0.0 else 0.0
            part = h if h < unused else (unused if unused > 0.0 else 0.0)
            if h > part:
                fx = ftrac - h
                vn = speed_after(v, fx - resist, inv_meq, two_ds)
            kforce = -h
    return g, timer, meq, w, favail, fx, kforce, vn, shifted, timer_next, part, clipped


@njit(**KERNEL)
def lift_and_coast(v, ve, g, forces, track, car, kers, state):
    """A segment with the throttle closed before a braking point (lift-and-coast).

    The engine brakes (its closed-throttle torque) and, with KERS, the machine
    harvests as much as allowed (:func:`hybridlap.models.kers.harvest_limit`),
    both on the rear axle and within its braking grip: the harvest first,
    engine braking what it leaves (the engine's overrun control).

    Returns
    -------
    (float, float, float)
        Tyre force [N] (≤ 0), the harvesting force [N] and the exit speed [m/s].
    """
    fy, nb, fz, resist = forces
    ds = track.segment_length
    e = engine_brake_force(ve, g, car)
    h = 0.0
    if kers is not None:
        w = ve * car.total_ratios[g] * car.inverse_wheel_radius
        h, _ = harvest_limit(car, kers, state[0], state[2], v, ve, g, w, ds)
    _, cap_r = braking_capacities(fy, nb, fz, car, g, e + h, resist)
    if e + h > cap_r:
        room = cap_r if cap_r > 0.0 else 0.0
        if h > room:
            h = room
        e = room - h
    fx = -(e + h)
    vn = speed_after(v, fx - resist, car.inverse_equivalent_mass[g], 2.0 * ds)
    return fx, h, vn


@njit(**KERNEL)
def upshift_held(i, v, dv, g, vb, car, ds):
    """Whether a car in gear ``g`` entering segment ``i`` at ``v`` [m/s] would brake
    within a shift time, and so keeps its gear past the upshift speed.

    A driver does not shift up just before a braking point: the shift would
    not finish (its torque cut lasts ``car.shift_time``) before the car shifts
    down again. The car meets the braking envelope ``vb`` (N+1 node speeds
    [m/s]) where the envelope falls (a braking zone or a tightening corner,
    not a corner's constant limit) to its speed, estimated as ``v`` plus the
    last segment's gain ``dv`` [m/s] per segment (the speed falls ahead only
    by braking); the test looks over the
    distance covered in a shift time at ``v`` plus two segments of ``ds`` [m].
    Only near the upshift speed (within 2 %) is it asked.
    """
    if g >= car.total_ratios.shape[0] - 1 or v < 0.98 * car.upshift_road_speed[g]:
        return False
    n = vb.shape[0] - 1
    gain = dv if dv > 0.0 else 0.0
    steps = int(v * car.shift_time / ds) + 2
    for step in range(1, steps + 1):
        k = i + step
        if k > n:
            k -= n
        if vb[k] <= v + gain * step and vb[k] < vb[k - 1]:
            return True
    return False


@njit(**KERNEL)
def gear_after(g, timer, vn, dt, fresh, shifted, timer_next, hold, car):
    """Gear and shift timer [s] for the next segment after one of ``dt`` [s] ending at ``vn``
    [m/s]. After an upshift inside the segment (``shifted``): the next gear and the
    rest of its torque cut (``timer_next``). Otherwise the shift timer runs down,
    then off the envelope the engine speed shifts up at the upshift speed and
    down below the downshift speed, each shift starting a torque cut; no upshift where
    the car is about to brake (``hold``, :func:`upshift_held`)."""
    if shifted:
        return g + 1, timer_next
    if timer > 0.0:
        timer -= dt
        if timer < 0.0:
            timer = 0.0
    if timer <= 0.0 and not fresh:
        ratio = car.total_ratios[g]
        wn = vn * ratio * car.inverse_wheel_radius
        if wn >= car.upshift_speed and g < car.total_ratios.shape[0] - 1 and not hold:
            return g + 1, car.shift_time
        if wn < car.downshift_speed and g > 0:
            return g - 1, car.shift_time
    return g, timer


@njit(**KERNEL)
def onto_envelope(v, vn, vcap, i, fx, kforce, meq, forces, ve, g, track, car, env):
    """A driven segment that would end above the envelope ends on it instead.

    Where the car reaches the envelope speed ``vcap`` [m/s] the segment's tyre
    force is the one that lands it there; if that force brakes, the segment is
    a braking one at the friction limit (:func:`braking_on_envelope`) and KERS
    does not deploy in it. Below the envelope a segment whose tyre force does
    not drive coasts.

    Returns
    -------
    tuple
        Exit speed [m/s], tyre force [N], KERS force [N], mode, gear,
        equivalent mass [kg], evaluation speed [m/s], (fy, nb, fz, resist) [N],
        and whether the segment ends on the envelope.
    """
    if vn < vcap:
        return vn, fx, kforce, (MODE_COAST if fx <= 0.0 else MODE_TRACTION), g, meq, ve, \
            forces, False
    fx = meq * (vcap * vcap - v * v) * (0.5 * track.inverse_segment_length) + forces[3]
    if fx < 0.0:
        ve, forces, g, meq, fx = braking_on_envelope(v, vcap, i, track, car, env)
        return vcap, fx, 0.0, MODE_BRAKING, g, meq, ve, forces, True
    return vcap, fx, (fx if kforce > fx else kforce), MODE_TRACTION, g, meq, ve, forces, True


@njit(**KERNEL)
def book_segment(i, v, ve, g, machine, fx, mode, forces, dt, energy, recovered, track, car, kers,
                 kout):
    """The KERS outputs of segment ``i``: its deployed force; in braking the
    braking-system split with the harvest (:func:`hybridlap.models.kers.harvest`);
    a harvest while driving or coasting into the store
    (:func:`hybridlap.models.kers.store_harvest`); then a flywheel's spin loss over
    ``dt`` [s] and the store energy at the segment's end.

    ``machine`` is (KERS force [N], KMODE_*, part-throttle force [N], clipped).
    Returns the stored and the recovered energy [J]."""
    kforce, kmode, part, clipped = machine
    kout.kers_force[i] = kforce
    kout.kers_mode[i] = kmode
    kout.part_throttle_force[i] = part
    kout.clipped[i] = 1 if clipped else 0
    kout.engine_brake_force[i] = 0.0
    kout.friction_front[i] = 0.0
    kout.friction_rear[i] = 0.0
    kout.front_capacity[i] = 0.0
    kout.rear_capacity[i] = 0.0
    if mode == MODE_BRAKING and kforce <= 0.0:
        fyb, nbb, fzb, resist_b = forces
        fb = -fx
        cap_f, cap_r = braking_capacities(fyb, nbb, fzb, car, g, fb, resist_b)
        e_f, h_f, front, rear, energy, recovered = harvest(
            car, kers, energy, recovered, v, ve, g, fb, engine_brake_force(ve, g, car),
            cap_r, track.segment_length, dt)
        kout.kers_force[i] = -h_f
        kout.kers_mode[i] = KMODE_BRAKING if h_f > 0.0 else KMODE_NONE
        kout.engine_brake_force[i] = e_f
        kout.friction_front[i] = front
        kout.friction_rear[i] = rear
        kout.front_capacity[i] = cap_f
        kout.rear_capacity[i] = cap_r
    elif kforce < 0.0:
        w = ve * car.total_ratios[g] * car.inverse_wheel_radius
        eta_all = harvest_efficiency(ve, g, w, car, kers, energy)
        energy, recovered = store_harvest(kers, energy, recovered, -kforce * track.segment_length,
                                          eta_all, dt)
        if kmode == KMODE_LIFT_COAST:
            kout.engine_brake_force[i] = -fx + kforce
    energy = spin_down(kers, energy, dt)
    kout.store_energy[i + 1] = energy
    return energy, recovered


@njit(**KERNEL)
def record_segment(out, i, vn, ve, g, fx, favail, resist, mode):
    """Write segment ``i`` (and node ``i`` + 1's speed [m/s]) into ``out`` (LapBuffers)."""
    out.speed[i + 1] = vn
    out.eval_speed[i] = ve
    out.gear[i] = g
    out.force[i] = fx
    out.engine_force_available[i] = favail
    out.resistance[i] = resist
    out.mode[i] = mode


@njit(**KERNEL)
def lift_segment(v, ve, vcap, i, g, forces, track, car, kers, env, state):
    """A segment of a lift-and-coast zone: throttle closed, the MGU-K harvesting
    (:func:`lift_and_coast`), and onto the braking envelope if it reaches it
    (:func:`onto_envelope`).

    Returns
    -------
    tuple
        Exit speed [m/s], tyre force [N], KERS force [N] (≤ 0), KERS mode, mode,
        gear, m_eq [kg], evaluation speed [m/s], the forces and whether the car
        ends on the envelope.
    """
    fx, h, vn = lift_and_coast(v, ve, g, forces, track, car, kers, state)
    kmode = KMODE_LIFT_COAST if h > 0.0 else KMODE_NONE
    vn, fx, kforce, mode, g, meq, ve, forces, fresh = onto_envelope(
        v, vn, vcap, i, fx, -h, car.equivalent_mass[g], forces, ve, g, track, car, env)
    if mode == MODE_BRAKING:
        kmode = KMODE_NONE
    return vn, fx, kforce, kmode, mode, g, meq, ve, forces, fresh


@njit(**KERNEL)
def after_segment(g, timer, v, vn, dt, fresh, shifted, timer_next, mode, kmode, hold, car):
    """The gear and shift timer for the next segment (:func:`gear_after`), and the
    speed step [m/s] that extrapolates its evaluation speed: this segment's, where
    the car went on accelerating in one gear (or coasting in a lift), else 0."""
    g_next, timer = gear_after(g, timer, vn, dt, fresh, shifted, timer_next, hold, car)
    smooth = not fresh and not shifted and g_next == g and (
        mode == MODE_TRACTION or (kmode == KMODE_LIFT_COAST and mode == MODE_COAST))
    return g_next, timer, (vn - v if smooth else 0.0)


@njit(**KERNEL)
def book_kers_segment(i, seg, flows, forces, state, mguh, track, car, kers, plan, kout):
    """Book a segment's KERS flows: the deployment (:func:`book_deployment`), which may
    lower the force and the exit speed where the store or a limit runs out; the
    harvest or the idle losses (:func:`book_segment`); the MGU-H's share of the
    engine's power on traction segments; the energy counted against the lap's and
    the zone's release limits.

    ``seg`` is (v, vn, ve, vcap [m/s], gear, engine speed [rad/s], m_eq [kg], mode);
    ``flows`` (tyre force, full-load force, KERS force [N], KERS mode, part-throttle
    share [N], clipped); ``state`` (stored, released, recovered) [J].

    Returns
    -------
    tuple
        Tyre force [N], exit speed [m/s], segment time [s], and the new (stored,
        released, recovered) [J].
    """
    v, vn, ve, vcap, g, w, meq, mode = seg
    fx, favail, kforce, kmode, part, clipped = flows
    energy, released, recovered = state
    ds = track.segment_length
    dt = 2.0 * ds / (v + vn)
    e_before = energy
    terminal = 0.0
    counted = 0.0
    if kforce > 0.0:
        kforce, fx, vn, drawn, counted, terminal = book_deployment(
            v, g, w, kforce, fx, vn, vcap, favail, plan.extra_force[i], forces, meq, car,
            kers, energy, ds)
        dt = 2.0 * ds / (v + vn)
        energy -= drawn
    energy, recovered = book_segment(i, v, ve, g, (kforce, kmode, part, clipped), fx,
                                     mode, forces, dt, energy, recovered, track, car,
                                     kers, kout)
    eh = 0.0
    if mguh and (mode == MODE_TRACTION or kmode == KMODE_DRIVE_HARVEST):
        # the engine's share of the tyre force, at the segment's mean speed; booked
        # with the MGU-K's draw or its harvest: one net flow through the store's
        # terminals, one I²R loss, from the store before the segment
        p_engine = (fx - kforce - plan.extra_force[i]) * 0.5 * (v + vn) \
            / car.driveline_efficiency
        eh = mguh_power(car, p_engine) * dt
        if eh > 0.0:
            inflow = 0.0
            if kforce < 0.0:
                w_h = ve * car.total_ratios[g] * car.inverse_wheel_radius
                inflow = -kforce * ds * harvest_efficiency(ve, g, w_h, car, kers, e_before)
            energy, out_k, eh = mguh_book(kers, e_before, terminal, eh, dt, inflow)
            kout.store_energy[i + 1] = energy
            if kers.rules.release_at_store and terminal > 0.0:
                counted = out_k
    kout.mguh_energy[i] = eh
    if counted > 0.0:
        released += counted
        z = plan.budget_zone[i]
        if z >= 0:
            kout.zone_spent[z] += counted
    return fx, vn, dt, energy, released, recovered


@njit(**KERNEL)
def reduction_floor(kers, period, p_prev, p_top, dt_prev):
    """The lowest MGU-K power at the wheels [W] the 2026 power-reduction limits (C5.12.6)
    allow in a segment, -inf where they do not apply.

    Our reading of C5.12.6 (quoted in the rule file ``fia-2026``): while the driver keeps
    full throttle, the power unit may reduce the driver's maximum power demand by at most
    ``power_reduction_rate`` (100 kW in any 1 s) and by at most ``power_reduction_total``
    (600 kW) in all, and the ERS-K's electrical power must stay above
    ``ers_power_floor`` (-250 kW) meanwhile. The ICE at full throttle gives what it can
    at its speed, so a reduction is the MGU-K's: where its deployment ends or tapers
    faster, or super-clipping begins, its power at the wheels falls from the last
    segment's ``p_prev`` [W] by at most rate × the last segment's time ``dt_prev`` [s],
    and never below the period's highest ``p_top`` [W] less the total. A full-throttle
    period (``period``: the last segment was a traction one) ends at a lift or braking.
    The hard limits (the taper, the machine, the store, the per-lap limits) stay above
    this floor: where they bind, the power falls faster (the rules' power cap wins).
    Not modelled: C5.12.4's 150 kW step held 1 s at the start of full throttle.
    """
    rules = kers.rules
    if not period or rules.power_reduction_rate == math.inf:
        return -math.inf
    floor = p_prev - rules.power_reduction_rate * dt_prev
    total = p_top - rules.power_reduction_total
    return floor if floor > total else total


@njit(**KERNEL)
def pass_start(start, state, vb, out, kers, kout):
    """The start of a forward pass: the speed at ``start.node`` [m/s] (capped by the
    envelope ``vb`` and the kernels' minimum speed), recorded in ``out``; the KERS
    state (stored energy, released, recovered [J]; zeros without KERS) and whether
    the pass may stop where it joins an earlier one (without KERS only)."""
    i = start.node
    v = start.speed if start.speed < vb[i] else vb[i]
    if v < MIN_SPEED:
        v = MIN_SPEED
    out.speed[i] = v
    out.clamped[i] = 1 if v >= vb[i] else 0
    energy, released, recovered = 0.0, 0.0, 0.0
    check_join = start.join.shape[0] == vb.shape[0]
    if kers is not None:
        energy, released, recovered = state
        kout.zone_spent[:] = 0.0
        kout.store_energy[i] = energy
        check_join = False
    return v, energy, released, recovered, check_join


@njit(**KERNEL)
def power_period(p_now, period, p_top, mode, dt):
    """C5.12's bookkeeping after a segment whose MGU-K power at the wheels was ``p_now``
    [W] and time ``dt`` [s]: whether the next segment continues a full-throttle period
    (this one drove), its last power and the period's highest [W], and ``dt``."""
    p_top = p_now if (not period or p_now > p_top) else p_top
    return mode == MODE_TRACTION, p_now, p_top, dt


@njit(**KERNEL)
def forward_pass(track, car, kers, plan, start, state, buffers):
    """Forward traction pass merged with the braking envelope, with optional KERS.

    Each segment is one of: a segment entered on the envelope whose coasting
    overshoots it (:func:`coast_or_brake`), or a driven segment
    (:func:`drive`), which may reach the envelope and brake onto it
    (:func:`braking_on_envelope`); with KERS the deployment is booked
    (:func:`book_deployment`) or the braking harvested
    (:func:`hybridlap.models.kers.harvest`). Forces are evaluated at the
    segment's mid speed extrapolated from the previous step while the car
    accelerates in one gear, at its entry speed at a zone start or after a
    shift, and at the braking lap's speed on braking segments; a lift-and-coast
    segment after another at the mid speed extrapolated too.

    Parameters
    ----------
    track, car : TrackRecord, CarRecord
    kers : KersRecord or None
        None for a lap without KERS (numba compiles the pass without KERS).
    plan : PlanRecord
    start : PassStart
        Runs from ``start.node`` at ``start.speed`` (capped by the envelope) to
        the end of the lap or, when ``stop_after`` ≥ 0, to the first node at or
        after it on the envelope. Without KERS, when ``start.join`` holds the
        envelope flags of an earlier pass, it stops at the first node where both
        passes sit on the envelope, since from there they are the same.
    state : KersState or None
        The store and the lap's rule counters at the start.
    buffers : tuple
        (Envelope, LapBuffers, KersBuffers or None, Reference or None): the
        envelope it rides, the arrays it fills from ``start.node`` on and, with
        KERS, the merged lap it may copy (:func:`replay_merged`) where it is
        provably the same: from a node where both sit on the envelope after
        braking until the pass next asks for KERS power.

    Returns
    -------
    (int, KersState or None)
        The node where the pass stopped (N when it ran the whole lap) and the
        KERS state there.
    """
    env, out, kout, ref = buffers
    n = track.normal_gravity.shape[0]
    ds = track.segment_length
    two_ds = 2.0 * ds
    vb = env.speed
    v, energy, released, recovered, check_join = pass_start(start, state, vb, out, kers, kout)
    lifting = plan.lift_coast.shape[0] == n
    # Straight Mode: in the plan's zones, once the switching time has run since the car
    # entered the zone (or left a braking segment inside it), on segments it drives
    straight_on = car.straight_mode and plan.straight_zone.shape[0] == n
    zone_time = 0.0
    mguh = kers is not None and kers.rules.mguh_allowed and car.mguh_share > 0.0
    # C5.12: the full-throttle period, the MGU-K's last power and the period's highest [W]
    period = variable(False)
    p_prev, p_top, dt_prev = 0.0, 0.0, 0.0
    fresh = variable(True)
    driving = variable(False)
    g = variable(0)
    timer = 0.0
    dv_prev = 0.0
    i = start.node
    while i < n:
        if kers is not None and fresh and not driving and out.clamped[i] == 1 and \
                start.stop_after < 0 and ref.resume[i] > i:
            # the same as the merged lap until node j: copy it, book its harvest
            j = ref.resume[i]
            energy, recovered = replay_merged(track, car, kers, ref.lap, i, j, energy,
                                              recovered, out, kout)
            v, g, timer, i = ref.lap.speed[j], ref.lap.gear[j - 1], 0.0, j
            # (the copied segments start after braking and use no MGU-K power)
            period, p_prev, p_top = ref.lap.mode[j - 1] == MODE_TRACTION, 0.0, 0.0
            dt_prev = 2.0 * ds / (ref.lap.speed[j - 1] + v)
            continue
        ve = v + 0.5 * dv_prev
        fy, nb, fz, fd, fr, fg = segment_forces(ve, track, i, car)
        resist = fd + fr + fg
        forces = (fy, nb, fz, resist)
        vcap = vb[i + 1]
        hold = upshift_held(i, v, dv_prev, g, vb, car, ds)
        # quick test: if even coasting overshoots the envelope, this segment brakes
        gb = braking_gear(v, car.braking_road_speed) if fresh else g
        kforce, w, part, timer_next = 0.0, 0.0, 0.0, 0.0
        shifted, clipped, straight, lift_seg = False, False, False, False
        kmode = KMODE_NONE
        if fresh and v * v - two_ds * resist * car.inverse_equivalent_mass[gb] >= vcap * vcap:
            g, meq, fx, mode, ve, forces = coast_or_brake(v, vcap, i, gb, ve, forces, track, car,
                                                          env)
            favail = 0.0
            vn = vcap
            out.clamped[i + 1] = 1
        elif lifting and plan.lift_coast[i] == 1:
            vn, fx, kforce, kmode, mode, g, meq, ve, forces, fresh = lift_segment(
                v, ve, vcap, i, g, forces, track, car, kers, env, (energy, released, recovered))
            lift_seg = mode == MODE_COAST
            favail = 0.0
            out.clamped[i + 1] = 1 if fresh else 0
        else:
            straight = straight_on and plan.straight_zone[i] == 1 and \
                zone_time >= car.aero_switch_time
            if straight:
                fy, nb, fz, fd, fr, fg = straight_segment_forces(ve, track, i, car)
                forces = (fy, nb, fz, fd + fr + fg)
            zone_left = math.inf
            if kers is not None and plan.budget_zone[i] >= 0:
                zone_left = plan.budget[plan.budget_zone[i]] - kout.zone_spent[plan.budget_zone[i]]
            floor = -math.inf if kers is None else reduction_floor(kers, period, p_prev, p_top,
                                                                   dt_prev)
            g, timer, meq, w, favail, fx, kforce, vn, shifted, timer_next, part, clipped = drive(
                v, ve, i, g, timer, fresh, driving, hold, forces, track, car, kers, plan,
                zone_left, (energy, released, recovered), floor)
            vn, fx, kforce, mode, g, meq, ve, forces, fresh = onto_envelope(
                v, vn, vcap, i, fx, kforce, meq, forces, ve, g, track, car, env)
            kmode = KMODE_DEPLOY if kforce > 0.0 else (
                KMODE_DRIVE_HARVEST if kforce < 0.0 else KMODE_NONE)
            out.clamped[i + 1] = 1 if fresh else 0
        dt = two_ds / (v + vn)
        if kers is not None:
            fx, vn, dt, energy, released, recovered = book_kers_segment(
                i, (v, vn, ve, vcap, g, w, meq, mode), (fx, favail, kforce, kmode, part, clipped),
                forces, (energy, released, recovered), mguh, track, car, kers, plan, kout)
            if lift_seg:        # a lift's engine braking, also where the MGU-K harvests nothing
                kout.engine_brake_force[i] = kforce - fx
            period, p_prev, p_top, dt_prev = power_period(kout.kers_force[i] * 0.5 * (v + vn),
                                                          period, p_top, mode, dt)
        record_segment(out, i, vn, ve, g, fx, favail, forces[3], mode)
        out.aero_mode[i] = 1 if (straight and mode != MODE_BRAKING) else 0
        if straight_on:
            in_zone = plan.straight_zone[i] == 1 and mode != MODE_BRAKING
            zone_time = zone_time + dt if in_zone else 0.0
        driving = mode == MODE_TRACTION
        g, timer, dv_prev = after_segment(g, timer, v, vn, dt, fresh, shifted, timer_next,
                                          mode, kmode, hold, car)
        v = vn
        if (check_join and fresh and start.join[i + 1] == 1) or (
                start.stop_after >= 0 and fresh and i + 1 >= start.stop_after):
            return i + 1, _state(kers, state, energy, released, recovered)
        i += 1
    return n, _state(kers, state, energy, released, recovered)


@njit(**KERNEL)
def replay_merged(track, car, kers, lap, i0, i1, energy, recovered, out, kout):
    """Copy segments ``i0`` … ``i1`` − 1 of the merged lap ``lap`` (LapBuffers) into
    ``out`` and book their harvest into ``kout`` (:func:`harvest_range`).

    Returns
    -------
    (float, float)
        Stored energy and energy recovered this lap after the last of them [J].
    """
    for k in range(i0, i1):
        out.speed[k + 1] = lap.speed[k + 1]
        out.gear[k] = lap.gear[k]
        out.force[k] = lap.force[k]
        out.engine_force_available[k] = lap.engine_force_available[k]
        out.resistance[k] = lap.resistance[k]
        out.mode[k] = lap.mode[k]
        out.eval_speed[k] = lap.eval_speed[k]
        out.aero_mode[k] = lap.aero_mode[k]
        out.clamped[k + 1] = 1 if lap.mode[k] == MODE_BRAKING else 0
    return harvest_range(track, car, kers, lap, i0, i1, energy, recovered, kout)


@njit(**KERNEL)
def resume_nodes(lap, joined, request, lift, out_resume):
    """Where a KERS pass on the merged lap ``lap`` (LapBuffers) may jump from each node.

    From node i, where the merged lap ends a braking segment (so it sits on
    the envelope, in a state that depends on the node alone), a pass that also
    sits on the envelope there, not driving, computes exactly the merged lap
    until it next asks anything of the machine (``request`` ≠ 0, per segment)
    or lifts and coasts (``lift`` = 1, per segment, or empty for none). It may
    jump to the last such node before that request, or to the lap's end when
    none comes. A node where a flying pass of the merged lap joined an earlier
    one (``joined``) is not crossed: the merged lap's two sides of it come from
    different passes. ``out_resume`` (N+1) gets the node, -1 for no jump.
    """
    n = lap.mode.shape[0]
    has_request = request.shape[0] == n
    has_lift = lift.shape[0] == n
    best = n
    out_resume[n] = -1
    for i in range(n - 1, -1, -1):
        if (has_request and request[i] != 0.0) or (has_lift and lift[i] == 1):
            best = -1                   # nothing copied over a segment that may use the machine
        if joined[i] == 1:
            out_resume[i] = -1
            best = -1
            if i >= 1 and lap.mode[i - 1] == MODE_BRAKING:
                best = i                # a range from below may end here
            continue
        if i >= 1 and lap.mode[i - 1] == MODE_BRAKING:
            if best == -1:
                best = i
            out_resume[i] = best if best > i else -1
        else:
            out_resume[i] = -1


@njit(**KERNEL)
def _state(kers, state, energy, released, recovered):
    """The KERS state at the end of a pass (None without KERS)."""
    if kers is None:
        return state
    return KersState(energy, released, recovered)


@njit(**ALLOCATING)
def with_flags(lap, clamped):
    """``lap`` (LapBuffers) writing its envelope flags into ``clamped`` instead."""
    return LapBuffers(lap.speed, lap.gear, lap.force, lap.engine_force_available, lap.resistance,
                      lap.mode, clamped, lap.eval_speed, lap.aero_mode)


@njit(**ALLOCATING)
def merged_lap(track, car, plan, start, extra_caps, env, out, flags):
    """The four passes of a lap without KERS: fill ``env`` and ``out``.

    Parameters
    ----------
    track, car, plan : TrackRecord, CarRecord, PlanRecord
    start : PassStart
        ``start.speed`` < 0: the flying lap. ≥ 0: one pass from this speed
        [m/s] at node ``start.node`` to the end of the lap (0 at node 0: the
        standing lap); nodes before ``start.node`` are left as they are.
    extra_caps : ndarray, shape (N+1,) or (0,)
        Extra node speed caps [m/s] (a pit lane's limit, a stop) on top of the
        cornering limits.
    env : Envelope
        Filled: cornering limits, node caps, braking envelope.
    out : LapBuffers
        Filled: the merged lap.
    flags : ndarray of int8, shape (2, N+1)
        Scratch space for the envelope flags of two passes.

    Returns
    -------
    int
        Number of flying passes run (0 for a single pass, -1 when the flying
        lap did not close in :data:`MAX_FLYING_PASSES`).
    """
    n = track.normal_gravity.shape[0]
    cornering_limits(track, car, env.segment_limit, env.node_cap)
    env.status[0] = STATUS_OK
    env.status[1] = -1
    for i in range(n):
        if not env.segment_limit[i] > 0.0:
            flag(env.status, STATUS_CANNOT_HOLD, i)
            break
    if extra_caps.shape[0] == n + 1:
        for j in range(n + 1):
            if extra_caps[j] < env.node_cap[j]:
                env.node_cap[j] = extra_caps[j]
    braking_envelope(track, car, env)
    stand = flags[0]
    no_join = np.empty(0, dtype=np.int8)
    flying = start.speed < 0.0
    first = 0 if flying else start.node
    v_first = start.speed if start.speed > 0.0 else 0.0
    env.joined[:] = 0
    forward_pass(track, car, None, plan, PassStart(first, v_first, -1, no_join), None,
                 (env, with_flags(out, stand), None, None))
    if not flying:
        return 0
    fly = flags[1]
    out_fly = with_flags(out, fly)
    for passes in range(1, MAX_FLYING_PASSES + 1):
        v0 = out.speed[n]
        stop, _ = forward_pass(track, car, None, plan, PassStart(0, v0, -1, stand), None,
                               (env, out_fly, None, None))
        if stop < n:
            env.joined[stop] = 1
        # the pass wrote its flags up to where it joined the last one; beyond that
        # node the two laps are the same, so the last pass's flags stay
        for j in range(stop + 1):
            stand[j] = fly[j]
        if abs(out.speed[n] - out.speed[0]) <= 1e-9 * (1.0 + out.speed[0]):
            return passes
    return -1


@njit(**ALLOCATING)
def kers_pass(track, car, kers, plan, start, periodic, state, env, out, kout, ref):
    """The fifth pass: the lap with KERS, on the envelope of the merged lap ``env``.

    Runs from ``start`` (PassStart: the merged lap's start speed at node 0 for
    a lap) in ``state``; when ``periodic`` (a flying lap) it repeats the pass
    from the speed it ended with, from the same initial state, until the lap
    ends at the speed it started with. ``ref`` (Reference) is the merged lap,
    which the pass copies where it is provably the same (:func:`forward_pass`).

    Returns
    -------
    (int, KersState)
        Number of passes run (-1 when a periodic lap did not close in
        :data:`MAX_KERS_PASSES`) and the state at the end of the lap.
    """
    n = track.normal_gravity.shape[0]
    v0 = start.speed
    end = state
    for passes in range(1, MAX_KERS_PASSES + 1):
        _, end = forward_pass(track, car, kers, plan,
                              PassStart(start.node, v0, start.stop_after, start.join), state,
                              (env, out, kout, ref))
        if not periodic or abs(out.speed[n] - out.speed[0]) <= 1e-9 * (1.0 + out.speed[0]):
            return passes, end
        v0 = out.speed[n]
    return -1, end
