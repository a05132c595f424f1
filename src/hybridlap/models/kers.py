"""KERS component models: stores, motor-generator limits, CVT and the braking split.

Power flows (SAE 2008-01-2964, "KERS layouts")::

    deploy:  store --(I²R)--> terminals --(η_e)--> shaft --(η_t)--> wheels
    harvest: wheels --(η_t)--> shaft --(η_e)--> terminals --(I²R)--> store

with η_e the motor-generator and controller efficiency and η_t the gears
between the shaft and the wheels. A flywheel store has no electrical stage
(η_e = 1) and loses energy to spin losses all the time.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def flywheel_speed(energy, inertia):
    """Flywheel speed from its energy, ω = sqrt(2 E / I) [rad/s] (E [J], I [kg·m²])."""
    return math.sqrt(2.0 * energy / inertia) if energy > 0.0 else 0.0


@njit(cache=True, inline="always")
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


@njit(cache=True)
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


@njit(cache=True, inline="always")
def cvt_can_transfer(flywheel_omega, input_omega, ratio_min, ratio_max):
    """Whether the CVT can couple the flywheel to its input shaft.

    The ratio it would need, ω_flywheel / ω_input, must lie in its range.
    """
    if input_omega <= 0.0:
        return False
    r = flywheel_omega / input_omega
    return ratio_min <= r <= ratio_max


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def braking_split(total_force, engine_brake_force, kers_capacity, balance_front,
                  rear_capacity, enforce_rear_limit):
    """The braking-system model of SAE 2008-01-2964 (Fig. 1) for one segment.

    1. the total braking force at the tyres is given;
    2. engine braking takes its share first;
    3. KERS takes what it can, on the rear axle only;
    4. the friction brakes take the rest, split by the brake balance.

    The paper then checks the rear axle against its friction limit; with
    ``enforce_rear_limit`` the KERS share is also cut so that the rear total
    (engine braking, KERS and rear friction brakes) stays within it.

    Parameters
    ----------
    total_force : float
        Tyre braking force the lap needs [N] (≥ 0).
    engine_brake_force : float
        Engine braking at the wheels available [N].
    kers_capacity : float
        Largest harvesting force KERS can take [N].
    balance_front : float
        Front share of friction braking [-].
    rear_capacity : float
        Rear axle friction limit under this braking [N].
    enforce_rear_limit : bool
        Cut the KERS share to respect ``rear_capacity``.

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
    engine = engine_brake_force if engine_brake_force < total_force else total_force
    rest = total_force - engine
    kers = kers_capacity if kers_capacity < rest else rest
    # rear total = engine + kers + (1 - b)(rest - kers) <= rear capacity
    b = balance_front
    if enforce_rear_limit and b > 0.0:
        room = (rear_capacity - engine - (1.0 - b) * rest) / b
        if kers > room:
            kers = room if room > 0.0 else 0.0
    friction = rest - kers
    return engine, kers, b * friction, (1.0 - b) * friction
