"""The channels of a finished lap: time, accelerations, engine operating point, fuel, brakes."""

from __future__ import annotations

from numba import njit

from ..models import KERNEL
from ..models.interp import interp_uniform_2d
from ..models.kers import braking_split, harvest, spin_down
from ..models.powertrain import clutch_engine_speed, fuel_mass_flow
from .braking import braking_capacities, engine_brake_force
from .forces import MIN_SPEED, segment_forces
from .records import KMODE_BRAKING, KMODE_NONE, MODE_BRAKING, KersState


@njit(**KERNEL)
def lap_channels(track, car, extra_force, lap, out):
    """Fill ``out`` (Channels) from the merged lap ``lap`` (LapBuffers).

    The engine gives the tyre force less ``extra_force`` (N) [N], within its
    full-load force (``extra_force`` < 0 is a harvest while driving, which the engine
    carries too, also where it takes all of the engine's force and the tyres none);
    while driving the throttle is open even where the extra force (KERS) carries all of
    it, so the engine burns at least its friction fuel (the map at zero torque); braking
    and coasting burn the overrun flow.

    Returns
    -------
    (float, float)
        Lap time [s] and fuel used [kg].
    """
    n = track.normal_gravity.shape[0]
    ds = track.segment_length
    radius = car.wheel_radius
    inv_r = car.inverse_wheel_radius
    eta = car.driveline_efficiency
    v = lap.speed
    lap_time = 0.0
    fuel = 0.0
    for i in range(n):
        dt = 2.0 * ds / (v[i] + v[i + 1])
        out.dt[i] = dt
        out.longitudinal_acceleration[i] = (v[i + 1] * v[i + 1] - v[i] * v[i]) / (2.0 * ds)
        out.lateral_acceleration[i] = v[i] * v[i] * track.curvature_lateral[i]
        g = lap.gear[i]
        ratio = car.total_ratios[g]
        w = clutch_engine_speed(v[i], ratio, inv_r, car.launch_speed, g == 0)
        fx = lap.force[i]
        favail = lap.engine_force_available[i]
        fe = 0.0
        # the engine drives where the tyres do, and where a harvest while driving
        # (extra_force < 0) takes all of its force (super-clipping onto a coast)
        drives = fx > 0.0 or extra_force[i] < 0.0
        if drives:
            fe = fx - extra_force[i]
            if fe < 0.0:
                fe = 0.0
            if fe > favail:
                fe = favail
        torque = fe * radius / (ratio * eta)
        out.engine_speed[i] = w
        out.engine_torque[i] = torque
        out.throttle[i] = fe / favail if favail > 0.0 else 0.0
        if drives and favail > 0.0:
            flow = interp_uniform_2d(w, torque, car.fuel_speed_origin, car.fuel_speed_inverse_step,
                                     car.fuel_torque_origin, car.fuel_torque_inverse_step,
                                     car.fuel_flow)
        else:
            flow = fuel_mass_flow(w, torque, car.fuel_speed_origin, car.fuel_speed_inverse_step,
                                  car.fuel_torque_origin, car.fuel_torque_inverse_step,
                                  car.fuel_flow, car.overrun_fuel_flow)
        out.fuel_mass_flow[i] = flow
        lap_time += dt
        fuel += flow * dt
    return lap_time, fuel


@njit(**KERNEL)
def stuck_segment(speed, first):
    """The first segment from ``first`` on whose two nodes both sit at the kernels'
    speed floor (the car does not move there), or -1."""
    floor = MIN_SPEED * (1.0 + 1e-9)
    for i in range(first, speed.shape[0] - 1):
        if speed[i] <= floor and speed[i + 1] <= floor:
            return i
    return -1


@njit(**KERNEL)
def braking_inputs(track, car, lap, i):
    """What the braking-system model needs of braking segment ``i`` of ``lap`` (LapBuffers),
    as the forward pass had it: (evaluation speed [m/s], gear, tyre braking force
    [N], engine braking available [N], front and rear axle braking grip [N],
    segment time [s])."""
    v = lap.speed
    ve = lap.eval_speed[i]
    fy, nb, fz, fd, fr, fg = segment_forces(ve, track, i, car)
    fb = -lap.force[i]
    g = lap.gear[i]
    cap_f, cap_r = braking_capacities(fy, nb, fz, car, g, fb, fd + fr + fg)
    dt = 2.0 * track.segment_length / (v[i] + v[i + 1])
    return ve, g, fb, engine_brake_force(ve, g, car), cap_f, cap_r, dt


@njit(**KERNEL)
def _clear_braking(out, i):
    out.engine_brake_force[i] = 0.0
    out.friction_front[i] = 0.0
    out.friction_rear[i] = 0.0
    out.front_capacity[i] = 0.0
    out.rear_capacity[i] = 0.0


@njit(**KERNEL)
def braking_channels(track, car, lap, out):
    """The braking-system split of a lap without KERS into ``out`` (KersBuffers):
    engine braking within the rear axle's room, the friction brakes by the
    brake balance (:func:`hybridlap.models.kers.braking_split`), and both
    axles' braking grip, in every braking segment of ``lap`` (LapBuffers)."""
    n = track.normal_gravity.shape[0]
    for i in range(n):
        if lap.mode[i] != MODE_BRAKING:
            _clear_braking(out, i)
            continue
        ve, g, fb, fe, cap_f, cap_r, dt = braking_inputs(track, car, lap, i)
        e_f, _, front, rear = braking_split(fb, fe, 0.0, car.brake_front, cap_r,
                                            car.brake_by_wire)
        out.engine_brake_force[i] = e_f
        out.friction_front[i] = front
        out.friction_rear[i] = rear
        out.front_capacity[i] = cap_f
        out.rear_capacity[i] = cap_r


@njit(**KERNEL)
def harvest_range(track, car, kers, lap, i0, i1, energy, recovered, out):
    """Book what ``kers`` harvests over segments ``i0`` … ``i1`` − 1 of ``lap`` (LapBuffers),
    with no deployment: the braking-system split with KERS in every braking segment
    (:func:`hybridlap.models.kers.harvest`, as the KERS pass books it) into ``out``
    (KersBuffers), a flywheel's spin loss in every segment, and the store energy at
    the nodes. No MGU-H energy: the KERS pass of a car with an MGU-H copies no
    driving segment (:func:`hybridlap.solver.lap.reference`).

    Returns
    -------
    (float, float)
        The stored energy and the energy recovered this lap after segment ``i1`` − 1 [J].
    """
    v = lap.speed
    for i in range(i0, i1):
        dt = 2.0 * track.segment_length / (v[i] + v[i + 1])
        out.kers_force[i] = 0.0
        out.kers_mode[i] = KMODE_NONE
        out.part_throttle_force[i] = 0.0
        out.clipped[i] = 0
        out.mguh_energy[i] = 0.0
        if lap.mode[i] == MODE_BRAKING:
            ve, g, fb, fe, cap_f, cap_r, dt = braking_inputs(track, car, lap, i)
            e_f, h_f, front, rear, energy, recovered = harvest(
                car, kers, energy, recovered, v[i], ve, g, fb, fe, cap_r,
                track.segment_length, dt)
            out.kers_force[i] = -h_f
            if h_f > 0.0:
                out.kers_mode[i] = KMODE_BRAKING
            out.engine_brake_force[i] = e_f
            out.friction_front[i] = front
            out.friction_rear[i] = rear
            out.front_capacity[i] = cap_f
            out.rear_capacity[i] = cap_r
        else:
            _clear_braking(out, i)
        energy = spin_down(kers, energy, dt)
        out.store_energy[i + 1] = energy
    return energy, recovered


@njit(**KERNEL)
def harvest_channels(track, car, kers, lap, state, out):
    """What ``kers`` harvests over the braking segments of the whole lap ``lap``
    (LapBuffers), with no deployment, from ``state`` (KersState), into ``out``
    (KersBuffers); see :func:`harvest_range`.

    Returns
    -------
    KersState
        The state at the end of the lap.
    """
    n = track.normal_gravity.shape[0]
    energy, released, recovered = state
    out.store_energy[0] = energy
    energy, recovered = harvest_range(track, car, kers, lap, 0, n, energy, recovered, out)
    return KersState(energy, released, recovered)
