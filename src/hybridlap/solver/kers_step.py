"""The KERS step of a driving segment: how much the machine deploys, and its booking.

The energy physics (machine and rule limits, the store's window and losses,
the release limit) is the one model of :mod:`hybridlap.models.kers`; this
module adds what only the lap knows: the speed the segment reaches with the
extra force, inside the rear tyres' grip (:func:`traction_force`). The harvest
of a braking segment is :func:`hybridlap.models.kers.harvest`, called by the
pass directly. SI units.
"""

from __future__ import annotations

import math

from numba import njit

from ..models import STEP
from ..models.interp import interp_uniform
from ..models.kers import (STORE_FLYWHEEL, deploy_draw, deploy_energy_cap,
                           electrical_efficiency, harvest_limit, machine_limit,
                           machine_power_at_wheels, release_share, rule_power_at_wheels,
                           terminal_energy_limit, usable_energy)
from .traction import speed_after, traction_force


@njit(**STEP)
def deploy_force(v, g, w, ftrac, forces, meq, car, kers, request, zone_left, energy, released,
                 saturated, ds):
    """The KERS force of a driving segment [N], sized before the segment is run.

    The force is the least of: the machine's (:func:`machine_limit`), the
    energy the store, the release limit and the zone's budget allow over the
    segment, and the power — the rule's at its point of measurement, the
    rules' speed cap and the plan's ``request`` [W] — over the segment's mean
    speed, F (v + v_next) / 2 ≤ P, with the speed cap taken at the segment's
    highest speed (a taper falls with speed); the machine's rated power
    (:func:`hybridlap.models.kers.machine_power_at_wheels`) holds at every speed of
    the segment, F v_next ≤ P_machine, and its torque at any speed (the force it
    allows does not change with speed). v_next is predicted with F = min(machine,
    P / v) inside the tyres' grip and corrected once (the corrected force is
    smaller, so its v_next is too). An electrical store's draw is then limited
    so that its I²R loss, at the shortest time the segment can take, still
    fits in the store (:func:`terminal_energy_limit`).

    Parameters
    ----------
    v : float
        Entry speed [m/s].
    g : int
        Gear.
    w : float
        Engine speed [rad/s].
    ftrac : float
        Engine and extra force offered [N].
    forces : tuple
        (fy, nb, fz, resist) of the segment [N].
    meq : float
        Equivalent mass in gear g [kg].
    request, zone_left : float
        The plan's power [W] and what the zone's budget has left [J] (inf for none).
    energy, released : float
        Stored energy and energy released this lap [J].
    saturated : bool
        The engine alone already saturates the tyres: the force is kept only
        for an upshift's torque cut, if one comes.
    ds : float
        Segment length [m].

    Returns
    -------
    (float, float, float, float)
        KERS force [N]; the machine's force over a torque cut and its cap as a
        segment mean [N] (for :func:`hybridlap.solver.traction.torque_cut`,
        0 unless saturated); the power the force was sized for [W].
    """
    fy, nb, fz, resist = forces
    fk, omega_m, eta_t = machine_limit(v, g, w, car, kers, energy, True)
    eta_all = eta_t * electrical_efficiency(kers, omega_m)
    rules = kers.rules
    p_w = rule_power_at_wheels(kers, eta_t, True)
    p_cap = interp_uniform(v, rules.cap_origin, rules.cap_inverse_step, rules.power_cap)
    if p_cap < p_w:
        p_w = p_cap
    if request < p_w:
        p_w = request
    e_cap = deploy_energy_cap(kers, energy, released, eta_all)
    zr_w = zone_left * eta_all if rules.release_at_store else zone_left
    if zr_w < e_cap:
        e_cap = zr_w
    if e_cap < 0.0:
        e_cap = 0.0
    fe_cap = e_cap / ds
    fk_machine = fk
    if fe_cap < fk:
        fk = fe_cap
    two_ds = 2.0 * ds
    fp = p_w / v
    f0 = fp if fp < fk else fk
    tot = traction_force(ftrac + f0, fy, nb, fz, car, g, resist)
    v2p = v * v + two_ds * (tot - resist) * car.inverse_equivalent_mass[g]
    vnp = math.sqrt(v2p) if v2p > v * v else v
    # a cap that falls with speed (the 2026 taper) binds at the segment's highest speed
    p_top = interp_uniform(vnp, rules.cap_origin, rules.cap_inverse_step, rules.power_cap)
    if p_top < p_w:
        p_w = p_top if p_top > 0.0 else 0.0
    fp = 2.0 * p_w / (v + vnp)
    if fp < fk:
        fk = fp
    # the machine's rated power binds at the segment's highest speed
    fm_top = machine_power_at_wheels(kers, eta_t, True) / vnp
    if fm_top < fk_machine:
        fk_machine = fm_top
    if fm_top < fk:
        fk = fm_top
    if fk > 0.0 and kers.store != STORE_FLYWHEEL:     # an electrical store's I²R
        limit, limited = terminal_energy_limit(kers, energy, fk * ds / eta_all,
                                               two_ds / (v + vnp))
        if limited:
            fk = limit * eta_all / ds if limit > 0.0 else 0.0
    kforce = fk if fk > 0.0 else 0.0
    if saturated:
        return 0.0, fk_machine if fk_machine < fp else fp, kforce, p_w
    return kforce, 0.0, 0.0, p_w


@njit(**STEP)
def book_deployment(v, g, w, kforce, fx, vn, vcap, fengine, extra, forces, meq, car, kers, energy,
                    ds):
    """The store's side of a segment's deployment, with a last guard.

    The force was sized for the shortest segment time; when the store cannot
    give its terminal energy plus its loss over the segment as run, the KERS
    force is scaled down, the engine fills what the tyres allow and the
    segment is run again.

    Parameters
    ----------
    v, vn, vcap : float
        Entry speed, exit speed and the envelope at the exit [m/s].
    kforce, fx : float
        KERS force and tyre force of the segment [N].
    fengine, extra : float
        Full-load engine force (less any torque cut) and extra force [N].
    forces, meq, car, kers, energy, ds
        As in :func:`deploy_force`.

    Returns
    -------
    (float, float, float, float, float, float)
        KERS force [N], tyre force [N], exit speed [m/s], energy drawn from the
        store [J], the energy that counts against the release limit [J] and the
        terminal energy [J].
    """
    _, omega_m, eta_t = machine_limit(v, g, w, car, kers, energy, True)
    eta_all = eta_t * electrical_efficiency(kers, omega_m)
    two_ds = 2.0 * ds
    dt = two_ds / (v + vn)
    work = kforce * ds
    terminal, loss = deploy_draw(kers, energy, work, eta_all, dt)
    avail = usable_energy(kers, energy)
    if terminal + loss > avail and terminal + loss > 0.0:
        scale = avail / (terminal + loss)
        if scale < 0.0:
            scale = 0.0
        kforce *= scale
        fy, nb, fz, resist = forces
        fx = traction_force(fengine + extra + kforce, fy, nb, fz, car, g, resist)
        vn = speed_after(v, fx - resist, car.inverse_equivalent_mass[g], two_ds)
        if vn > vcap:
            vn = vcap
            fx = meq * (vn * vn - v * v) / two_ds + resist
            if kforce > fx:
                kforce = fx if fx > 0.0 else 0.0
        dt = two_ds / (v + vn)
        work = kforce * ds
        terminal, loss = deploy_draw(kers, energy, work, eta_all, dt)
    return kforce, fx, vn, terminal + loss, release_share(kers, work, terminal), terminal


@njit(**STEP)
def drive_harvest(v, vn, ve, g, w, request, car, kers, energy, recovered, ds):
    """The harvesting force of a driving segment [N] for a plan's ``request`` < 0 [W].

    The plan's power over the segment's mean speed (entered at ``v``, leaving
    at ``vn`` without the harvest [m/s], so the mean is at most that), within
    :func:`hybridlap.models.kers.harvest_limit` with the rule power at the
    segment's highest speed. ``-inf`` asks for as much as allowed.

    Returns
    -------
    (float, bool)
        The force [N] (≥ 0) and whether the limits cut the plan's power.
    """
    v_power = vn if vn > v else v
    fh, _ = harvest_limit(car, kers, energy, recovered, v_power, ve, g, w, ds)
    f_req = -request * 2.0 / (v + vn)
    if f_req <= fh:
        return f_req, False
    return fh, math.isfinite(f_req)


@njit(**STEP)
def harvest_efficiency(v, g, w, car, kers, energy):
    """η_t η_e of the machine generating at ``v`` [m/s] in gear ``g`` (engine speed
    ``w`` [rad/s]) with the stored ``energy`` [J] [-]."""
    _, omega_m, eta_t = machine_limit(v, g, w, car, kers, energy, False)
    return eta_t * electrical_efficiency(kers, omega_m)
