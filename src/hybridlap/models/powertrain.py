"""Powertrain: engine maps, gearbox, tractive force and the equivalent mass."""

from __future__ import annotations

import numpy as np
from numba import njit

from . import KERNEL, STEP

from .interp import interp_uniform, interp_uniform_2d


@njit(**KERNEL)
def engine_speed(speed, total_ratio, inverse_wheel_radius):
    """Engine speed with the clutch closed, ω_e = v τ / R.

    Parameters
    ----------
    speed : float
        Vehicle speed [m/s].
    total_ratio : float
        Gear ratio times final drive τ [-].
    inverse_wheel_radius : float
        1 / R, R the rolling radius [1/m].

    Returns
    -------
    float
        ω_e [rad/s].
    """
    return speed * total_ratio * inverse_wheel_radius


@njit(**KERNEL)
def full_load_torque(omega, omega0, inv_domega, torque_table):
    """Full-load engine torque from its map [N·m] at engine speed ``omega`` [rad/s].

    ``torque_table`` is sampled at ``omega0 + k/inv_domega`` [rad/s].
    """
    return interp_uniform(omega, omega0, inv_domega, torque_table)


@njit(**KERNEL)
def tractive_force(engine_torque, total_ratio, efficiency, inverse_wheel_radius):
    """Force at the driven wheels from an engine torque, F = T τ η / R.

    Parameters
    ----------
    engine_torque : float
        [N·m].
    total_ratio : float
        τ [-].
    efficiency : float
        Driveline efficiency η [-].
    inverse_wheel_radius : float
        1 / R [1/m].

    Returns
    -------
    float
        [N].
    """
    return engine_torque * total_ratio * efficiency * inverse_wheel_radius


@njit(**KERNEL)
def fuel_mass_flow(omega, torque, omega0, inv_domega, torque0, inv_dtorque, flow_table,
                   overrun_flow):
    """Fuel mass flow from the engine's map [kg/s].

    Parameters
    ----------
    omega : float
        Engine speed [rad/s].
    torque : float
        Brake torque [N·m]; with no positive torque the throttle is closed and
        the flow is ``overrun_flow``.
    omega0, inv_domega, torque0, inv_dtorque : float
        Origins [rad/s, N·m] and inverse spacings [s/rad, 1/(N·m)] of the grids of ``flow_table``.
    flow_table : ndarray, shape (n_speed, n_torque)
        Fuel mass flow [kg/s].
    overrun_flow : float
        Flow with the throttle closed [kg/s] (0 with fuel cut-off).
    """
    if torque <= 0.0:
        return overrun_flow
    return interp_uniform_2d(omega, torque, omega0, inv_domega, torque0, inv_dtorque, flow_table)


def equivalent_mass(mass, wheel_inertia, driveline_inertia, engine_inertia,
                    final_ratio, total_ratio, wheel_radius):
    """Equivalent mass of car and rotating driveline, Eq. (6) in SAE 2008-01-2964.

    m_eq = m + Σ J_i τ_i² / R², with the wheels at τ = 1, the gearbox output and
    differential at the final-drive ratio and the engine side at the total ratio.
    A plain NumPy function (the car is packed once, not per segment): every
    argument may be a float or an array, for example ``total_ratio`` per gear.

    Parameters
    ----------
    mass : float or ndarray
        Vehicle mass [kg].
    wheel_inertia : float
        All four wheels with tyres and brake discs [kg·m²].
    driveline_inertia : float
        Parts turning at final-drive input speed [kg·m²].
    engine_inertia : float
        Parts turning at engine speed: crank, clutch, gearbox input [kg·m²].
    final_ratio, total_ratio : float or ndarray
        τ_f and τ_g τ_f [-].
    wheel_radius : float
        R [m].

    Returns
    -------
    float or ndarray
        m_eq [kg].
    """
    return mass + (wheel_inertia + driveline_inertia * final_ratio ** 2
                   + engine_inertia * total_ratio ** 2) / wheel_radius ** 2


@njit(**KERNEL)
def clutch_engine_speed(speed, total_ratio, inverse_wheel_radius, launch_speed, first_gear):
    """Engine speed, allowing the clutch to slip in first gear below launch speed.

    Parameters
    ----------
    speed, total_ratio, inverse_wheel_radius : float
        As in :func:`engine_speed`.
    launch_speed : float
        Engine speed held by a slipping clutch at launch [rad/s].
    first_gear : bool
        Whether the gear is first (the only one that slips).

    Returns
    -------
    float
        [rad/s].
    """
    w = speed * total_ratio * inverse_wheel_radius
    if first_gear and w < launch_speed:
        return launch_speed
    return w


@njit(**STEP)
def best_gear(speed, total_ratios, inverse_wheel_radius, rev_limit, upshift_speed, launch_speed,
              efficiency, omega0, inv_domega, torque_table):
    """Gear that gives the largest full-load tractive force at this speed.

    The paper starts every traction zone in this gear. Gears that would run at
    or above the upshift speed are excluded (the gearbox would shift out of
    them at once), unless no other gear is left; first gear may slip its clutch.

    Returns
    -------
    int
        Gear index (0 = first).
    """
    best = -1
    best_force = -1.0
    top = total_ratios.shape[0] - 1
    for g in range(total_ratios.shape[0]):
        w = clutch_engine_speed(speed, total_ratios[g], inverse_wheel_radius, launch_speed, g == 0)
        if w > rev_limit or (w >= upshift_speed and g < top):
            continue
        f = tractive_force(full_load_torque(w, omega0, inv_domega, torque_table),
                           total_ratios[g], efficiency, inverse_wheel_radius)
        if f > best_force:
            best_force = f
            best = g
    if best < 0:
        return top
    return best


@njit(**KERNEL)
def braking_gear(speed, braking_road_speed):
    """Gear while braking: the highest gear whose braking speed band starts below
    ``speed`` (a car at the rev limit in gear g, held there before a braking
    point, brakes in g).

    The driver shifts down as the revs fall: out of gear g + 1 once the engine
    falls below the downshift speed, or earlier, as soon as gear g can take the
    speed within the rev limit. The gear is never above the one a car at this
    speed can be in (the engine at or below its rev limit), so a car that
    reaches a braking point shifts down there or holds its gear, never up.
    ``braking_road_speed[g]`` is the car speed where the band of gear g starts,
    max(ω_down R / τ_g, ω_rev R / τ_(g-1)) (0 for first gear; see
    :func:`braking_road_speeds`).

    Parameters
    ----------
    speed : float
        [m/s].
    braking_road_speed : ndarray
        Lowest car speed at which the car brakes in each gear [m/s], increasing.

    Returns
    -------
    int
        Gear index (0 = first).
    """
    for g in range(braking_road_speed.shape[0] - 1, 0, -1):
        if speed > braking_road_speed[g] * (1.0 + 1e-9):
            return g
    return 0


def braking_road_speeds(total_ratios, wheel_radius, rev_limit, downshift_speed):
    """The car speed [m/s] at which each gear's braking band starts (first gear: 0).

    Gear g (g ≥ 1) holds while braking from ω_down R / τ_g (the downshift
    engine speed ``downshift_speed`` [rad/s] in it) or from ω_rev R / τ_(g-1)
    (the rev limit ``rev_limit`` [rad/s] in the gear below), whichever is
    higher; ``total_ratios`` τ [-], ``wheel_radius`` R [m].
    """
    ratios = np.asarray(total_ratios, dtype=float)
    down = downshift_speed * wheel_radius / ratios
    band = down.copy()
    band[0] = 0.0
    band[1:] = np.maximum(down[1:], rev_limit * wheel_radius / ratios[:-1])
    return band
