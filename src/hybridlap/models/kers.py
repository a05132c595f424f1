"""KERS component models: stores, motor-generator limits, CVT and the braking split.

Power flows (SAE 2008-01-2964, "KERS layouts")::

    deploy:  store --(I²R)--> terminals --(η_e)--> shaft --(η_t)--> wheels
    harvest: wheels --(η_t)--> shaft --(η_e)--> terminals --(I²R)--> store

with η_e the motor-generator and controller efficiency and η_t the gears
between the shaft and the wheels. An electrical store is a supercapacitor
(V = sqrt(2 E / C)) or a battery (an open-circuit voltage linear in the stored
energy); both lose I²R with I = P / V. A flywheel store has no electrical stage
(η_e = 1) and loses energy to spin losses all the time.
"""

from __future__ import annotations

import math

from numba import njit

from . import KERNEL
from .interp import interp_uniform

STORE_SUPERCAPACITOR = 0
"""Store kind: a supercapacitor behind a motor-generator and its controller."""
STORE_FLYWHEEL = 1
"""Store kind: a flywheel behind a CVT."""
STORE_BATTERY = 2
"""Store kind: a battery (open-circuit voltage linear in its energy) behind a
motor-generator and its controller."""

POSITION_ENGINE = 0
"""Machine position: the engine side of the gearbox (layout E1)."""
POSITION_GEARBOX_OUTPUT = 1
"""Machine position: the gearbox output (layouts E2 and M1)."""
POSITION_HALF_SHAFTS = 2
"""Machine position: the half-shafts (layout E3)."""


@njit(**KERNEL)
def supercapacitor_voltage(energy, capacitance):
    """Voltage of a capacitor holding ``energy``, V = sqrt(2 E / C).

    Parameters
    ----------
    energy : float
        Stored energy, absolute [J].
    capacitance : float
        C [F].

    Returns
    -------
    float
        [V].
    """
    return math.sqrt(2.0 * energy / capacitance) if energy > 0.0 else 0.0


@njit(**KERNEL)
def supercapacitor_loss(terminal_power, voltage, resistance):
    """Internal resistance loss I² R with the current from P = V I.

    Parameters
    ----------
    terminal_power : float
        Power through the terminals [W] (either direction).
    voltage : float
        Capacitor voltage [V]; the loss grows as it falls.
    resistance : float
        Internal resistance R [Ω].

    Returns
    -------
    float
        Loss [W].
    """
    if voltage <= 0.0:
        return 0.0
    current = terminal_power / voltage
    return current * current * resistance


@njit(**KERNEL)
def battery_voltage(energy, voltage_empty, voltage_per_energy):
    """Open-circuit voltage of a battery, V = V_0 + k E, floored at 0.

    Parameters
    ----------
    energy : float
        Stored energy above the bottom of the battery's own window [J].
    voltage_empty : float
        V_0, the open-circuit voltage with the window empty [V].
    voltage_per_energy : float
        k [V/J] (0 for a constant voltage).

    Returns
    -------
    float
        [V].
    """
    v = voltage_empty + voltage_per_energy * energy
    return v if v > 0.0 else 0.0


@njit(**KERNEL)
def flywheel_speed(energy, inertia):
    """Flywheel speed from its energy, ω = sqrt(2 E / I) [rad/s] (E [J], I [kg·m²])."""
    return math.sqrt(2.0 * energy / inertia) if energy > 0.0 else 0.0


@njit(**KERNEL)
def flywheel_spin_loss(omega, loss_torque, loss_torque_per_speed):
    """Spin-loss power of a flywheel, P = (a + b ω) ω.

    Parameters
    ----------
    omega : float
        Flywheel speed [rad/s].
    loss_torque : float
        Constant loss torque a (bearings) [N·m].
    loss_torque_per_speed : float
        Loss torque per speed b (windage) [N·m·s/rad].

    Returns
    -------
    float
        [W].
    """
    return (loss_torque + loss_torque_per_speed * omega) * omega


@njit(**KERNEL)
def flywheel_coast_down(omega0, time, inertia, loss_torque, loss_torque_per_speed):
    """Closed-form coast-down of a flywheel with loss torque a + b ω.

    I dω/dt = −(a + b ω) gives ω(t) = (ω0 + a/b) exp(−b t / I) − a/b while ω > 0
    (and ω0 − a t / I when b = 0).

    Parameters
    ----------
    omega0 : float
        Speed at t = 0 [rad/s].
    time : float
        [s].
    inertia : float
        I [kg·m²].
    loss_torque, loss_torque_per_speed : float
        a [N·m], b [N·m·s/rad].

    Returns
    -------
    float
        ω(t) [rad/s], floored at 0.
    """
    if loss_torque_per_speed == 0.0:
        w = omega0 - loss_torque * time / inertia
    else:
        c = loss_torque / loss_torque_per_speed
        w = (omega0 + c) * math.exp(-loss_torque_per_speed * time / inertia) - c
    return w if w > 0.0 else 0.0


@njit(**KERNEL)
def cvt_can_transfer(flywheel_omega, input_omega, ratio_min, ratio_max):
    """Whether the CVT can couple the flywheel to its input shaft.

    The ratio it would need, ω_flywheel / ω_input, must lie in its range.
    """
    if input_omega <= 0.0:
        return False
    r = flywheel_omega / input_omega
    return ratio_min <= r <= ratio_max


@njit(**KERNEL)
def motor_wheel_force_limit(motor_omega, force_per_torque, max_power, max_torque, max_speed,
                            transmission_efficiency, deploy):
    """Largest wheel force of a motor-generator from its torque, power and speed limits.

    Parameters
    ----------
    motor_omega : float
        Motor speed [rad/s].
    force_per_torque : float
        Wheel force per shaft torque before losses [1/m]: ratio / R for a
        fixed ratio to the wheels, ratio·τ_gear / R through the gearbox (E1).
    max_power : float
        Shaft power limit [W].
    max_torque : float
        Shaft torque limit [N·m].
    max_speed : float
        [rad/s]; above it the machine gives nothing.
    transmission_efficiency : float
        η_t [-].
    deploy : bool
        Motoring (wheel force = shaft force × η_t) or generating (÷ η_t).

    Returns
    -------
    float
        [N] (≥ 0).
    """
    if motor_omega <= 0.0 or motor_omega > max_speed:
        return 0.0
    torque = max_torque
    if torque * motor_omega > max_power:
        torque = max_power / motor_omega
    eta = transmission_efficiency if deploy else 1.0 / transmission_efficiency
    return torque * force_per_torque * eta


@njit(**KERNEL)
def braking_split(total_force, engine_brake_force, kers_capacity, balance_front,
                  rear_capacity, brake_by_wire):
    """The braking-system model for one segment: who brakes how much.

    The braking force at the tyres is given (the lap's). Without brake-by-wire
    the friction brakes split their force by the balance β and engine braking
    E and the KERS harvest H act on the rear on top of it, so that the rear
    carries (1 − β) F + β (E + H): E + H may not exceed the rear's room
    (X_r − (1 − β) F) / β. The harvest takes the room first, engine braking
    what it leaves (the engine's overrun control gives less), the friction
    brakes the rest. This is the order of SAE 2008-01-2964 (Fig. 1) where the
    rear has room for both, and keeps the rear axle within its limit where it
    has not; the front, which the friction brakes alone load, is within its
    limit wherever the lap's braking is. With brake-by-wire the balance holds
    the whole force: the rear's share (1 − β) F is shared by the harvest,
    engine braking and the rear friction brakes, in that order.

    Parameters
    ----------
    total_force : float
        Tyre braking force the lap needs [N] (≥ 0).
    engine_brake_force : float
        Closed-throttle engine braking at the wheels [N].
    kers_capacity : float
        Largest harvesting force KERS can take [N].
    balance_front : float
        Brake balance, front share [-] (of the friction brakes, or of all
        braking with brake-by-wire).
    rear_capacity : float
        Rear axle braking grip under this braking [N].
    brake_by_wire : bool

    Returns
    -------
    engine : float
        Engine braking force [N].
    kers : float
        KERS harvesting force [N].
    front : float
        Front friction brake force [N].
    rear : float
        Rear friction brake force [N].
    """
    b = balance_front
    f = total_force
    if not f > 0.0:
        return 0.0, 0.0, 0.0, 0.0    # a segment onto the envelope that the resistances brake
    if brake_by_wire:
        room = (1.0 - b) * f
    else:
        room = (rear_capacity - (1.0 - b) * f) / b
        if room > f:
            room = f
    if room < 0.0:
        room = 0.0
    kers = kers_capacity if kers_capacity < room else room
    if kers < 0.0:
        kers = 0.0
    engine = engine_brake_force if engine_brake_force < room - kers else room - kers
    if engine < 0.0:
        engine = 0.0
    if brake_by_wire:
        rear = room - kers - engine
        return engine, kers, b * f, rear if rear > 0.0 else 0.0
    friction = f - engine - kers
    if friction < 0.0:
        friction = 0.0                 # rounding where the harvest and engine take all of it
    return engine, kers, b * friction, (1.0 - b) * friction


# ============================================================================ the energy model
# One model of the KERS energy flows, used by the lap kernel's KERS pass, the fuel
# consumption optimiser, the recoverable-energy analysis and the power flows. Its
# functions take the kernels' records (:mod:`hybridlap.solver.records`: ``kers`` a
# KersRecord with its ``rules``, ``car`` a CarRecord) and floats in SI units.


@njit(**KERNEL)
def electrical_efficiency(kers, motor_omega):
    """Motor-generator and controller efficiency η_e at a motor speed [rad/s] [-]
    (1 for a flywheel)."""
    return interp_uniform(motor_omega, kers.efficiency_origin, kers.efficiency_inverse_step,
                          kers.efficiency)


@njit(**KERNEL)
def machine_limit(v, g, engine_omega, car, kers, energy, deploy):
    """The KERS machine at speed ``v`` [m/s] in gear ``g``: its largest wheel force and efficiencies.

    An electrical machine is limited by its torque, power and speed
    (:func:`motor_wheel_force_limit`); on the engine side of the gearbox (E1)
    it turns with the engine (``engine_omega`` [rad/s]) and drives through the
    gearbox. A flywheel transfers its CVT's rated power while the CVT can
    couple it to its input shaft (:func:`cvt_can_transfer`), which depends on
    the stored ``energy`` [J].

    Returns
    -------
    force : float
        Largest wheel force of the machine [N] (≥ 0).
    motor_omega : float
        Motor speed (flywheel: CVT input speed) [rad/s].
    eta_t : float
        Transmission efficiency between the shaft and the wheels [-].
    """
    inv_r = car.inverse_wheel_radius
    eta_t = kers.transmission_efficiency
    if kers.position == POSITION_ENGINE:          # E1: turns with the engine, through the gearbox
        omega_m = engine_omega * kers.speed_ratio
        per_torque = kers.speed_ratio * car.total_ratios[g] * inv_r
        eta_t = eta_t * car.driveline_efficiency
    else:
        omega_m = v * kers.speed_ratio * inv_r
        per_torque = kers.speed_ratio * inv_r
    if kers.store != STORE_FLYWHEEL:           # an electrical machine
        f = motor_wheel_force_limit(omega_m, per_torque, kers.max_power, kers.max_torque,
                                    kers.max_speed, eta_t, deploy)
    elif not machine_coupled(kers, energy, omega_m):
        f = 0.0
    else:
        power = kers.max_power * (eta_t if deploy else 1.0 / eta_t)
        f = power / v if v > 0.0 else 0.0
    return f, omega_m, eta_t


@njit(**KERNEL)
def machine_coupled(kers, energy, motor_omega):
    """Whether the machine can pass power at the stored ``energy`` [J] and the motor
    (CVT input) speed ``motor_omega`` [rad/s]: an electrical machine always; a
    flywheel while its CVT can couple it (:func:`cvt_can_transfer`)."""
    if kers.store != STORE_FLYWHEEL:
        return True
    return cvt_can_transfer(flywheel_speed(energy, kers.flywheel_inertia), motor_omega,
                            kers.cvt_ratio_min, kers.cvt_ratio_max)


@njit(**KERNEL)
def machine_power_at_wheels(kers, eta_t, deploy):
    """The machine's rated shaft power (a flywheel's: its CVT's) expressed at the wheels [W]
    (``eta_t`` [-] from :func:`machine_limit`). The wheel force it allows falls as 1 / v, so
    over a segment it binds at the segment's highest speed."""
    return kers.max_power * (eta_t if deploy else 1.0 / eta_t)


@njit(**KERNEL)
def rule_power_at_wheels(kers, eta_t, deploy):
    """The rule power limit expressed at the wheels [W] (``eta_t`` [-] from
    :func:`machine_limit` when the rules measure it at the motor shaft)."""
    rules = kers.rules
    if rules.power_at_motor:
        return rules.power_limit * (eta_t if deploy else 1.0 / eta_t)
    return rules.power_limit


@njit(**KERNEL)
def store_voltage(kers, energy):
    """Voltage [V] of an electrical store holding ``energy`` [J]: a supercapacitor's
    sqrt(2 E / C) (:func:`supercapacitor_voltage`), a battery's open-circuit voltage
    (:func:`battery_voltage`)."""
    if kers.store == STORE_BATTERY:
        return battery_voltage(energy, kers.voltage_empty, kers.voltage_per_energy)
    return supercapacitor_voltage(energy, kers.capacitance)


@njit(**KERNEL)
def store_loss(kers, energy, terminal_power):
    """Store loss power [W] at a terminal power [W]: I²R with I = P / V at the store's
    voltage for ``energy`` [J] (:func:`store_voltage`; a supercapacitor's or a battery's),
    0 for a flywheel (whose loss is its spin loss)."""
    if kers.store == STORE_SUPERCAPACITOR:
        return supercapacitor_loss(terminal_power, supercapacitor_voltage(energy, kers.capacitance),
                                   kers.resistance)
    if kers.store == STORE_BATTERY:
        return supercapacitor_loss(terminal_power, battery_voltage(
            energy, kers.voltage_empty, kers.voltage_per_energy), kers.resistance)
    return 0.0


@njit(**KERNEL)
def usable_energy(kers, energy):
    """The usable energy [J] of a store holding ``energy`` [J] (absolute): what lies above
    its window's bottom, 0 below it (a flywheel coasting below its usable window)."""
    e = energy - kers.energy_min
    return e if e > 0.0 else 0.0


@njit(**KERNEL)
def spin_down(kers, energy, dt):
    """Stored energy [J] after ``dt`` [s] of a flywheel's spin losses (none for an
    electrical store), floored at 0 (the flywheel at rest).

    The loss is paid from the store whatever its state: a flywheel at its window's
    bottom (its minimum usable speed) goes on slowing, below its usable window. Its
    absolute energy (the ``store_energy`` channel) then lies below ``energy_min``; its
    usable energy (:func:`usable_energy`) and the state of charge are 0 there, and it
    deploys nothing until harvesting has spun it back above the bottom. A deploying
    segment draws at most the usable energy at its start, and its own spin loss may then
    take it below the bottom by that loss (in continuous time: the flywheel empties its
    window during the segment and coasts for the rest of it)."""
    if kers.store == STORE_FLYWHEEL:
        energy -= flywheel_spin_loss(flywheel_speed(energy, kers.flywheel_inertia),
                                     kers.spin_loss_torque, kers.spin_loss_per_speed) * dt
    if energy < 0.0:
        energy = 0.0
    return energy


@njit(**KERNEL)
def deploy_energy_cap(kers, energy, released, eta_all):
    """Largest deployment of one segment as wheel work [J]: what the store holds
    above its window's bottom and what the per-lap release limit leaves, both
    at the wheels through ``eta_all`` = η_t η_e [-] (store losses aside)."""
    e_cap = usable_energy(kers, energy) * eta_all
    rem = kers.rules.release_limit - released
    if rem < 0.0:
        rem = 0.0
    rem_w = rem * eta_all if kers.rules.release_at_store else rem
    if rem_w < e_cap:
        e_cap = rem_w
    return e_cap


@njit(**KERNEL)
def release_share(kers, work, terminal):
    """What a deployment of ``work`` at the wheels [J], ``terminal`` [J] out of the
    store's terminals, counts against the per-lap release limit [J]."""
    return terminal if kers.rules.release_at_store else work


@njit(**KERNEL)
def terminal_energy_limit(kers, energy, terminal, dt):
    """The terminal energy [J] a deployment may draw in ``dt`` [s].

    ``terminal`` [J] unless the store, with the I²R loss of that draw, cannot
    give it; then the largest draw whose terminal energy plus loss empties the
    window exactly (:func:`usable_energy`). The loss of a draw E over dt is
    E² R / (V² dt) (P = V I), so the limit is the positive root of
    E + c E² = E_avail, c = R / (V² dt).

    Returns
    -------
    (float, bool)
        The draw [J] and whether the store limited it.
    """
    avail = usable_energy(kers, energy)
    volt = store_voltage(kers, energy)
    cq = kers.resistance / (volt * volt * dt) if volt > 0.0 else 0.0
    if terminal + cq * terminal * terminal > avail:
        if cq > 0.0:
            return (math.sqrt(1.0 + 4.0 * cq * avail) - 1.0) / (2.0 * cq), True
        return avail, True
    return terminal, False


@njit(**KERNEL)
def deploy_draw(kers, energy, work, eta_all, dt):
    """The store side of a deployment of ``work`` [J] at the wheels over ``dt`` [s].

    Returns
    -------
    (float, float)
        Terminal energy ``work / eta_all`` [J] and the store's own loss over
        the segment (I²R for a supercapacitor) [J].
    """
    terminal = work / eta_all
    return terminal, store_loss(kers, energy, terminal / dt) * dt


@njit(**KERNEL)
def harvest_limit(car, kers, energy, recovered, v_power, v_eval, g, engine_omega, ds):
    """Largest harvesting force of a segment at the wheels [N], and η_t η_e [-].

    The least of the machine's generating limit at the evaluation speed
    ``v_eval`` [m/s] (:func:`machine_limit`, ``engine_omega`` [rad/s] for a
    machine on the engine side), its rated power and the rule power at
    ``v_power`` [m/s] (the segment's highest speed, so that both hold all
    through it: :func:`machine_power_at_wheels`; an electrical machine that would
    pass its speed limit at ``v_power`` takes nothing), the store's room and the per-lap recovery limit, over the segment length
    ``ds`` [m], from the stored ``energy`` and the energy ``recovered`` so far
    this lap [J]. Never negative.
    """
    fh, omega_m, eta_t = machine_limit(v_eval, g, engine_omega, car, kers, energy, False)
    if kers.store != STORE_FLYWHEEL and v_eval > 0.0 and \
            omega_m * v_power > kers.max_speed * v_eval:
        fh = 0.0        # it would pass its speed limit at the segment's highest speed
    eta_all = eta_t * electrical_efficiency(kers, omega_m)
    p_w = rule_power_at_wheels(kers, eta_t, False)
    p_m = machine_power_at_wheels(kers, eta_t, False)
    if p_m < p_w:
        p_w = p_m
    if p_w / v_power < fh:
        fh = p_w / v_power
    room = (kers.energy_max - energy) / (eta_all * ds)
    if room < fh:
        fh = room
    rules = kers.rules
    rem = rules.recovery_limit - recovered
    rem_f = rem / (eta_all * ds) if rules.recovery_at_store else rem / ds
    if rem_f < fh:
        fh = rem_f
    if fh < 0.0:
        fh = 0.0
    return fh, eta_all


@njit(**KERNEL)
def store_harvest(kers, energy, recovered, work, eta_all, dt):
    """Book a harvest of ``work`` [J] at the wheels over ``dt`` [s] into the store.

    The store gains η_t η_e (``eta_all``) of it less its I²R loss; the rule's
    recovery counter grows by what it measures (the terminal energy or the
    wheel work). Returns the stored and the recovered energy [J].
    """
    terminal = work * eta_all
    gain = terminal - store_loss(kers, energy, terminal / dt) * dt
    if gain > 0.0:
        energy += gain
    recovered += terminal if kers.rules.recovery_at_store else work
    return energy, recovered


@njit(**KERNEL)
def harvest(car, kers, energy, recovered, v_entry, v_eval, g, tyre_force, engine_force,
            rear_capacity, ds, dt):
    """One braking segment with KERS: the braking-system split and the store's gain.

    The KERS may take, at the wheels, what :func:`harvest_limit` allows with
    the machine's and the rule's power at the segment's entry speed (its highest); the
    braking-system model (:func:`braking_split`) then gives KERS what it can
    within the rear axle's room, engine braking what is left of it, and the
    friction brakes the rest by the brake balance. The store gains η_t η_e of
    the KERS work, less its I²R loss (:func:`store_harvest`).

    Parameters
    ----------
    car, kers : CarRecord, KersRecord
    energy, recovered : float
        Stored energy and the energy recovered so far this lap [J].
    v_entry, v_eval : float
        Entry speed and force-evaluation speed of the segment [m/s].
    g : int
        Braking gear.
    tyre_force : float
        Tyre braking force the segment needs [N] (≥ 0).
    engine_force : float
        Closed-throttle engine braking available at the wheels [N].
    rear_capacity : float
        Rear axle friction limit under this braking [N].
    ds, dt : float
        Segment length [m] and time [s].

    Returns
    -------
    (float, float, float, float, float, float)
        Engine braking, KERS and front and rear friction-brake forces [N], and
        the stored energy and recovered energy after the segment [J].
    """
    omega_e = v_eval * car.total_ratios[g] * car.inverse_wheel_radius
    fh, eta_all = harvest_limit(car, kers, energy, recovered, v_entry, v_eval, g, omega_e, ds)
    e_f, h_f, front, rear = braking_split(tyre_force, engine_force, fh, car.brake_front,
                                          rear_capacity, car.brake_by_wire)
    energy, recovered = store_harvest(kers, energy, recovered, h_f * ds, eta_all, dt)
    return e_f, h_f, front, rear, energy, recovered


@njit(**KERNEL)
def mguh_power(car, engine_power):
    """The MGU-H's electrical power [W] at an engine brake power [W]: the car's share of
    it (its exhaust energy recovered), at most the MGU-H's limit; 0 without an MGU-H
    or with the engine not driving."""
    if engine_power <= 0.0 or car.mguh_share <= 0.0:
        return 0.0
    p = car.mguh_share * engine_power
    return p if p < car.mguh_max_power else car.mguh_max_power


@njit(**KERNEL)
def mguh_book(kers, energy, terminal, eh, dt, inflow):
    """The store's side of a segment in which the MGU-H gives ``eh`` [J] of electrical
    energy while the MGU-K draws ``terminal`` [J] at the store's terminals or gives it
    ``inflow`` [J] (a harvest while driving), over ``dt`` [s].

    The MGU-H feeds the MGU-K directly first where the rules allow it
    (``mguh_to_mguk``: that energy is outside the store's per-lap limits), the rest
    charges the store. The store sees the net flow through its terminals, with its I²R
    loss at that flow (:func:`store_loss`; one loss of the sum, not one per machine),
    from the stored ``energy`` before the segment [J]. Where the store would overflow
    its window, the MGU-H harvests less: the net flow x that fills it exactly,
    x − c x² = room with the loss c x² (c = R / (V² dt)), so that an MGU-H that finds
    the store full books nothing.

    Returns
    -------
    (float, float, float)
        The stored energy after the segment [J], the terminal energy the store gave the
        MGU-K [J] (what counts against a release limit at the store) and the MGU-H
        energy used [J].
    """
    direct = 0.0
    if kers.rules.mguh_to_mguk:
        direct = eh if eh < terminal else terminal
    out = terminal - direct
    net = (eh - direct) - out + inflow
    after = energy + net - store_loss(kers, energy, abs(net) / dt) * dt
    if after > kers.energy_max:
        room = kers.energy_max - energy
        if room < 0.0:
            room = 0.0
        c = store_loss(kers, energy, 1.0 / dt) * dt       # the loss of a net flow x is c x²
        disc = 1.0 - 4.0 * c * room
        x = (1.0 - math.sqrt(disc)) / (2.0 * c) if c > 0.0 and disc >= 0.0 else room
        cut = net - x
        eh = eh - cut if eh > cut else 0.0
        after = kers.energy_max
    return after, out, eh
