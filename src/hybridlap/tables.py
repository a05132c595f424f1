"""The lap's CSV tables: unit-suffixed columns built from a :class:`hybridlap.LapResult`.

``hybridlap lap`` writes these as ``channels.csv`` and ``zones.csv``;
:meth:`hybridlap.LapResult.to_frame` and :meth:`~hybridlap.LapResult.zone_frame`
return them, as ``FCOResult.to_frame()``, ``LTOResult.to_frame()`` and
``RaceResult.to_frame()`` do for the optimisers.

The functions take any object with the ``channels`` and ``zones`` DataFrames of
a LapResult (SI columns named by quantity) and return new DataFrames; they
import nothing from the solver.
"""

from __future__ import annotations

from .units import MS_TO_KMH, RPM

__all__ = ["channels_frame", "zones_frame", "CHANNEL_COLUMNS", "ZONE_COLUMNS"]

CHANNEL_COLUMNS = {
    "distance": "distance_m",
    "time": "time_s",
    "dt": "dt_s",
    "time_end": "time_end_s",
    "speed": "speed_mps",
    "speed_kmh": "speed_kmh",
    "longitudinal_acceleration": "longitudinal_acceleration_mps2",
    "lateral_acceleration": "lateral_acceleration_mps2",
    "curvature": "curvature_1pm",
    "gear": "gear",
    "engine_speed": "engine_speed_radps",
    "engine_speed_rpm": "engine_speed_rpm",
    "engine_torque": "engine_torque_nm",
    "throttle": "throttle",
    "engine_power": "engine_power_w",
    "tractive_force": "tractive_force_n",
    "brake_force": "brake_force_n",
    "brake_power": "brake_power_w",
    "resistance_force": "resistance_force_n",
    "cornering_limit": "cornering_limit_mps",
    "mode": "mode",
    "fuel_mass_flow": "fuel_mass_flow_kgps",
    "fuel_used": "fuel_used_kg",
    "engine_brake_force": "engine_brake_force_n",
    "friction_brake_front": "friction_brake_front_n",
    "friction_brake_rear": "friction_brake_rear_n",
    "brake_pressure_front": "brake_pressure_front_pa",
    "brake_pressure_rear": "brake_pressure_rear_pa",
    "front_axle_capacity": "front_axle_capacity_n",
    "rear_axle_capacity": "rear_axle_capacity_n",
    "kers_force": "kers_force_n",
    "kers_power": "kers_power_w",
    "mguh_power": "mguh_power_w",
    "fuel_energy_flow": "fuel_energy_flow_w",
    "store_energy": "store_energy_j",
    "state_of_charge": "state_of_charge",
}
"""Channel -> CSV column with its unit (``_1pm`` is 1/m; ``mode`` -1 braking, 0 coast,
1 traction; ``kers_mode`` 0 idle, 1 deploying, 2 braking regeneration, 3 harvesting while
driving, 4 lift-and-coast; ``kers_clipped`` 1 where the plan asked for more than allowed;
``aero_mode`` 0 Corner, 1 Straight Mode). Channels not listed keep their name."""

ZONE_COLUMNS = {
    "start_distance": "start_distance_m",
    "end_distance": "end_distance_m",
    "length": "length_m",
    "entry_speed": "entry_speed_mps",
    "exit_speed": "exit_speed_mps",
}
"""Zone column -> CSV column with its unit."""


def channels_frame(lap):
    """The lap channels for ``channels.csv``: unit-suffixed columns, plus km/h and rpm.

    One row per segment, values at the segment start (``time_s`` is the time at
    the segment's start), plus ``dt_s``, the time spent on the segment, and
    ``time_end_s = time_s + dt_s``, the time at its end, so that ``time_end_s`` of
    the last row is the lap time.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    DataFrame
        :attr:`LapResult.channels` renamed by :data:`CHANNEL_COLUMNS`, with
        ``time_end_s`` [s] after ``dt_s``, ``speed_kmh`` [km/h] after the speed and ``engine_speed_rpm`` [rpm] after
        the engine speed.
    """
    ch = lap.channels.copy()
    if "time" in ch.columns and "dt" in ch.columns:
        ch.insert(ch.columns.get_loc("dt") + 1, "time_end", ch["time"] + ch["dt"])
    if "speed" in ch.columns:
        ch.insert(ch.columns.get_loc("speed") + 1, "speed_kmh", ch["speed"] * MS_TO_KMH)
    if "engine_speed" in ch.columns:
        ch.insert(ch.columns.get_loc("engine_speed") + 1, "engine_speed_rpm",
                  ch["engine_speed"] / RPM)
    return ch.rename(columns=CHANNEL_COLUMNS)


def zones_frame(lap):
    """The traction and braking zones for ``zones.csv``, unit-suffixed, speeds also in km/h.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    DataFrame
        :attr:`LapResult.zones` (``zone`` numbered as every command numbers it,
        :mod:`hybridlap.zone_numbering`) renamed by :data:`ZONE_COLUMNS`, with
        ``entry_speed_kmh`` and ``exit_speed_kmh`` [km/h] after their m/s columns.
    """
    z = lap.zones.copy()
    for col in ("entry_speed", "exit_speed"):
        if col in z.columns:
            z.insert(z.columns.get_loc(col) + 1, f"{col}_kmh", z[col] * MS_TO_KMH)
    return z.rename(columns=ZONE_COLUMNS)
