"""Convert a validated :class:`~hybridlap.vehicle.model.Car` into the kernels' record.

Tables are resampled onto uniform grids in SI units so that every lookup in the
kernel is O(1); see :class:`hybridlap.solver.records.CarRecord`.
"""

from __future__ import annotations

import numpy as np

from ..models.powertrain import braking_road_speeds, equivalent_mass
from ..solver.records import CarRecord
from ..units import KMH, RPM
from .fuel_map import friction_torque, willans_fuel_mass_flow
from .model import AXLES, Car, WillansFuelMap

AERO_DV = 1.0
"""Largest aero table grid spacing [km/h] (the data's own unit)."""
ENGINE_DRPM = 25.0
"""Largest torque table grid spacing [rpm]."""
FUEL_DRPM = 100.0
"""Largest fuel map speed grid spacing [rpm]."""
FUEL_DT = 2.5
"""Largest fuel map torque grid spacing [N·m]."""
FINEST = 1e-3
"""Smallest spacing, as a fraction of the largest, that :func:`grid_step` will use."""


def grid_step(breakpoints: np.ndarray, largest: float) -> float:
    """The largest grid spacing ≤ ``largest`` on which every breakpoint lies.

    Tables are linear between their data points; resampled on such a grid
    they stay exactly the same function. Breakpoints with no common divisor
    above ``FINEST * largest`` get that finest spacing (then approximate).
    """
    x = np.asarray(breakpoints, dtype=float)
    offsets = x - x[0]
    finest = FINEST * largest
    for k in range(1, int(round(1.0 / FINEST)) + 1):
        h = largest / k
        q = offsets / h
        if np.all(np.abs(q - np.round(q)) <= 1e-9 * np.maximum(1.0, q)):
            return h
    return finest


def _uniform(x_src: np.ndarray, y_src: np.ndarray, step: float, start: float = 0.0):
    end = max(float(x_src[-1]), start + step)
    n = int(np.ceil((end - start) / step)) + 1
    grid = start + step * np.arange(n)
    return grid, np.interp(grid, x_src, y_src)


def fuel_flow_table(car: Car) -> tuple[np.ndarray, float, float, float, float]:
    """Fuel mass flow [kg/s] on a uniform (engine speed, torque) grid, and the grid.

    The kernel interpolates the *flow* bilinearly
    (:func:`hybridlap.models.interp.interp_uniform_2d`), so the table is built
    so that this interpolation is the car file's map:

    - ``kind = "flow-table"``: the file's flows on a grid that holds every one
      of its speeds and torques (:func:`grid_step`), so that the kernel's
      bilinear interpolation is the bilinear interpolation of the file's
      table, exactly. A row that rises with torque at every listed speed
      rises with torque everywhere (the car file checks that it does).
    - ``kind = "willans"``: the closed form
      (:func:`hybridlap.vehicle.fuel_map.willans_fuel_mass_flow`) at every
      :data:`FUEL_DRPM` and :data:`FUEL_DT`, from rest to the rev limit (or the
      torque map's top speed) and past the peak full-load torque. Linear in
      torque, so exact between the torques; between the speeds the friction's
      ω² term is interpolated linearly, within k ω_step² / 4 / (η_i H).

    Outside the grid the kernel holds the edge values. The engine never runs
    there: the car file checks that a flow table spans the launch speed, the
    rev limit and the full-load torque, and the Willans grid is built to span
    them.

    Closed throttle (no brake torque) is the overrun flow, which
    :func:`hybridlap.models.powertrain.fuel_mass_flow` takes separately.

    Returns
    -------
    flow : ndarray, shape (n_speed, n_torque)
        [kg/s].
    speed_origin, speed_step : float
        First engine speed of the grid and its spacing [rad/s].
    torque_origin, torque_step : float
        First torque of the grid (0) and its spacing [N·m].
    """
    fm = car.engine.fuel_map
    if isinstance(fm, WillansFuelMap):
        top_rpm = max(car.engine.rev_limit_rpm, car.engine.speed_rpm[-1])
        rpm_grid = FUEL_DRPM * np.arange(int(np.ceil(top_rpm / FUEL_DRPM)) + 1)
        _, peak = car.engine.peak_torque_up_to_rev_limit()
        tq_grid = FUEL_DT * np.arange(int(np.ceil(peak / FUEL_DT)) + 2)
        omega = rpm_grid * RPM
        friction = friction_torque(omega, fm.friction_torque_nm,
                                   fm.friction_torque_per_krpm_nm / (1000.0 * RPM))
        flow = willans_fuel_mass_flow(omega[:, None], tq_grid[None, :], friction[:, None],
                                      fm.indicated_efficiency,
                                      fm.lower_heating_value_mjkg * 1e6)
        return flow, 0.0, FUEL_DRPM * RPM, 0.0, FUEL_DT
    rpm = np.asarray(fm.speed_rpm, dtype=float)
    tq = np.asarray(fm.torque_nm, dtype=float)
    table = np.asarray(fm.fuel_flow_gs, dtype=float) / 1000.0
    d_rpm = grid_step(rpm, FUEL_DRPM)
    d_tq = grid_step(tq, FUEL_DT)
    rpm_grid = rpm[0] + d_rpm * np.arange(int(round((rpm[-1] - rpm[0]) / d_rpm)) + 1)
    tq_grid = d_tq * np.arange(int(round(tq[-1] / d_tq)) + 1)
    # bilinear: linear in torque along each of the file's speeds, then linear in speed
    along_torque = np.array([np.interp(tq_grid, tq, row) for row in table])
    flow = np.array([np.interp(rpm_grid, rpm, col) for col in along_torque.T]).T
    return flow, rpm[0] * RPM, d_rpm * RPM, 0.0, d_tq


def equivalent_masses(car: Car, mass: float | None = None) -> np.ndarray:
    """Equivalent mass per gear, Eq. (6) of SAE 2008-01-2964 [kg]
    (:func:`hybridlap.models.powertrain.equivalent_mass`)."""
    j = car.inertia
    return equivalent_mass(car.total_mass if mass is None else mass, j.wheels_kgm2,
                           j.driveline_kgm2, j.engine_kgm2, car.gearbox.final_drive,
                           car.total_ratios, car.geometry.wheel_radius_m)


def transfer_gains(car: Car, mass: float, meq: np.ndarray) -> np.ndarray:
    """Longitudinal load transfer per newton of net force, per gear [-]
    (:func:`hybridlap.models.loads.load_transfer_gain`)."""
    g = car.geometry
    return mass * g.cg_height_m / (g.wheelbase_m * meq)


def _mass_fields(car: Car, mass: float) -> dict:
    """The fields of a car record that depend on its mass [kg]: the equivalent masses,
    the load-transfer gains and their reciprocals."""
    meq = equivalent_masses(car, mass)
    gain = transfer_gains(car, mass, meq)
    with np.errstate(divide="ignore"):
        inverse_gain = 1.0 / gain
    return {"equivalent_mass": meq, "inverse_equivalent_mass": 1.0 / meq,
            "transfer_gain": gain, "inverse_transfer_gain": inverse_gain}


def with_mass(record: CarRecord, car: Car, mass: float) -> CarRecord:
    """``record`` of ``car`` at another total ``mass`` [kg]: only the mass, the
    equivalent masses and the load-transfer gains change, so this is much
    cheaper than :func:`pack_car`."""
    mass = float(mass)
    return record._replace(mass=mass, **_mass_fields(car, mass))


def _aero_points(a) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """An aero table's speeds [km/h], lift and drag areas [m²]; a single point becomes
    a constant (two points)."""
    speed = np.asarray(a.speed_kmh, dtype=float)
    if speed.size == 1:
        return np.array([0.0, 1.0]), np.repeat(a.lift_area_m2, 2), np.repeat(a.drag_area_m2, 2)
    return speed, np.asarray(a.lift_area_m2, dtype=float), np.asarray(a.drag_area_m2, dtype=float)


def pack_car(car: Car, mass: float | None = None) -> CarRecord:
    """The kernels' record of ``car`` (SI units); ``mass`` [kg] overrides the total mass."""
    m = car.total_mass if mass is None else float(mass)
    g, a, t, e, gb = car.geometry, car.aero, car.tyre, car.engine, car.gearbox

    speed, lift, dragc = _aero_points(a)
    sm = a.straight_mode
    if sm is None:
        # resample in the data's unit (km/h) so that the breakpoints stay on the grid
        dv = grid_step(np.concatenate(([0.0], speed)), AERO_DV)
        _, lift_tab = _uniform(speed, lift, dv)
        _, drag_tab = _uniform(speed, dragc, dv)
        s_lift, s_drag = lift_tab, drag_tab
    else:
        # both modes on one grid that holds the breakpoints of both
        s_speed, s_lift_pts, s_drag_pts = _aero_points(sm)
        dv = grid_step(np.concatenate(([0.0], speed, s_speed)), AERO_DV)
        size = int(round(max(speed[-1], s_speed[-1], dv) / dv)) + 1

        def on_grid(x, y):
            tab = _uniform(x, y, dv)[1]          # held at its last value beyond its end
            return np.concatenate((tab, np.full(max(size - tab.size, 0), tab[-1])))[:size]

        lift_tab, drag_tab = on_grid(speed, lift), on_grid(speed, dragc)
        s_lift, s_drag = on_grid(s_speed, s_lift_pts), on_grid(s_speed, s_drag_pts)

    rpm = np.asarray(e.speed_rpm, dtype=float)
    drpm = grid_step(np.concatenate(([0.0], rpm)), ENGINE_DRPM)
    _, torque_tab = _uniform(rpm, np.asarray(e.full_load_torque_nm), drpm)
    _, brake_tab = _uniform(rpm, np.asarray(e.braking_torque_nm), drpm)

    axles = [t.axle(name) for name in AXLES]
    rear = axles[1]

    def axle_values(name: str) -> np.ndarray:
        return np.array([float(a[name]) for a in axles])

    flow, w0, dw, t0, dt = fuel_flow_table(car)
    ratios = np.ascontiguousarray(car.total_ratios, dtype=float)
    radius = float(g.wheel_radius_m)
    return CarRecord(
        mass=m, air_density=float(a.air_density_kgm3),
        front_weight=float(g.front_weight_fraction), wheelbase=float(g.wheelbase_m),
        cg_height=float(g.cg_height_m), aero_front=float(a.front_balance),
        mu_lateral=axle_values("mu_lateral"), mu_braking=axle_values("mu_braking"),
        load_sensitivity=axle_values("load_sensitivity"),
        inverse_nominal_load=1.0 / axle_values("nominal_load_n"),
        brake_to_lateral=axle_values("mu_braking") / axle_values("mu_lateral"),
        traction_to_lateral=float(rear["mu_traction"] / rear["mu_lateral"]),
        roll_transfer=np.array([g.roll_stiffness_front * g.cg_height_m / g.track_front_m,
                                (1.0 - g.roll_stiffness_front) * g.cg_height_m / g.track_rear_m]),
        brake_by_wire=bool(car.brakes.brake_by_wire),
        rolling_f0=float(t.rolling_f0),
        rolling_k=float(t.rolling_k_s2m2), wheel_radius=radius, inverse_wheel_radius=1.0 / radius,
        final_drive=float(gb.final_drive), driveline_efficiency=float(gb.efficiency),
        shift_time=float(gb.shift_time_s), upshift_speed=gb.upshift_rpm * RPM,
        downshift_speed=gb.downshift_rpm * RPM, rev_limit=e.rev_limit_rpm * RPM,
        launch_speed=e.launch_rpm * RPM,
        speed_bound=float(max(1.2 * car.top_speed_at_rev_limit(), 40.0)),
        brake_front=float(car.brakes.balance_front),
        overrun_fuel_flow=car.engine.fuel_map.overrun_fuel_flow_gs / 1000.0,
        aero_origin=0.0, aero_inverse_step=1.0 / (dv * KMH), lift_area=lift_tab,
        drag_area=drag_tab,
        engine_origin=0.0, engine_inverse_step=1.0 / (drpm * RPM), full_load_torque=torque_tab,
        braking_torque=brake_tab,
        fuel_speed_origin=w0, fuel_speed_inverse_step=1.0 / dw, fuel_torque_origin=t0,
        fuel_torque_inverse_step=1.0 / dt, fuel_flow=np.ascontiguousarray(flow),
        total_ratios=ratios,
        upshift_road_speed=gb.upshift_rpm * RPM * radius / ratios,
        braking_road_speed=braking_road_speeds(ratios, radius, e.rev_limit_rpm * RPM,
                                               gb.downshift_rpm * RPM),
        fuel_heating_value=(np.nan if e.fuel_lower_heating_value_mjkg is None
                            else e.fuel_lower_heating_value_mjkg * 1e6),
        mguh_share=0.0 if car.mguh is None else float(car.mguh.harvest_share),
        mguh_max_power=0.0 if car.mguh is None else car.mguh.max_power_kw * 1e3,
        straight_mode=sm is not None, straight_lift_area=np.ascontiguousarray(s_lift),
        straight_drag_area=np.ascontiguousarray(s_drag),
        straight_aero_front=float(a.front_balance if sm is None else sm.front_balance),
        aero_switch_time=0.0 if sm is None else float(sm.switch_time_s),
        **_mass_fields(car, m))
