"""The typed records that carry a lap's inputs and outputs into the numba kernels.

Every kernel takes a few of these records instead of long argument lists or
float vectors indexed by position. They are :class:`typing.NamedTuple`\\ s of
floats, integers, booleans and NumPy arrays, which numba types field by field:
an attribute is resolved at compile time and costs nothing at run time. The
public layer builds them (:func:`hybridlap.vehicle.pack.car_record`,
:func:`hybridlap.kers.pack.kers_record`, :func:`track_record`) and the kernels
only read them, except the arrays of :class:`LapBuffers`, :class:`KersBuffers`
and :class:`Envelope`, which the passes fill in place.

All quantities are SI (m, s, kg, N, W, J, rad). Tables are sampled on uniform
grids, given by their origin and the inverse of their spacing (a multiplication
instead of a division on the kernels' critical path).

Enumerations are module-level integers, so that numba folds them as constants.
This module imports only the KERS model's enumerations: the numba core and the
public layer both depend on it, never the other way round.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

# ---------------------------------------------------------------------- enumerations
MODE_BRAKING = -1
"""Segment mode: the tyres brake (the car is on the braking envelope)."""
MODE_COAST = 0
"""Segment mode: no tyre force either way (coasting, a shift's torque cut)."""
MODE_TRACTION = 1
"""Segment mode: the driven axle pushes."""

# KERS store kinds and machine positions: defined by the KERS model that reads them
from ..models.kers import (POSITION_ENGINE, POSITION_GEARBOX_OUTPUT,  # noqa: E402,F401
                           POSITION_HALF_SHAFTS, STORE_BATTERY, STORE_FLYWHEEL,
                           STORE_SUPERCAPACITOR)


STATUS_OK = 0
"""Every limit of the lap was found."""
STATUS_CANNOT_HOLD = 1
"""A segment's cornering limit is zero: the car cannot hold it even at rest."""
STATUS_NOT_CONVERGED = 2
"""An iteration of the kernel (a grip or brake-system root) did not converge."""


KMODE_NONE = 0
"""The KERS machine idle in the segment."""
KMODE_DEPLOY = 1
"""Deploying (driving the wheels)."""
KMODE_BRAKING = 2
"""Harvesting in a braking segment (regeneration)."""
KMODE_DRIVE_HARVEST = 3
"""Harvesting while driving: the engine's unused force (part-throttle harvesting),
then a cut of the drive (super-clipping); see ``KersBuffers.part_throttle_force``."""
KMODE_LIFT_COAST = 4
"""Harvesting with the throttle closed before a braking point (lift-and-coast)."""


class TrackRecord(NamedTuple):
    """A discretised lap as the kernels see it: N segments of equal length.

    The per-segment arrays are the road factors of
    :func:`hybridlap.models.loads.road_factors`, so that the passes need no
    trigonometry.
    """

    segment_length: float            # ds [m]
    inverse_segment_length: float    # 1 / ds [1/m]
    normal_gravity: np.ndarray       # (N,) g cos θ cos φ [m/s²]
    lateral_gravity: np.ndarray      # (N,) g cos θ sin φ [m/s²]
    along_gravity: np.ndarray        # (N,) g sin θ [m/s²]
    curvature_lateral: np.ndarray    # (N,) κ cos φ [1/m]
    curvature_normal: np.ndarray     # (N,) κ sin φ [1/m]


class CarRecord(NamedTuple):
    """The car as the kernels see it (see :mod:`hybridlap.vehicle.model` for the sources)."""

    mass: float                      # vehicle with driver, fuel and KERS [kg]
    air_density: float               # [kg/m³]
    front_weight: float              # static front weight share [-]
    wheelbase: float                 # [m]
    cg_height: float                 # [m]
    aero_front: float                # front share of downforce [-]
    mu_lateral: np.ndarray           # (2,) per axle (front, rear): μ0 lateral [-]
    mu_braking: np.ndarray           # (2,) μ0 braking [-]
    load_sensitivity: np.ndarray     # (2,) s [-]
    inverse_nominal_load: np.ndarray  # (2,) 1 / F_z0 per tyre [1/N]
    brake_to_lateral: np.ndarray     # (2,) μ_braking / μ_lateral [-] (one load sensitivity per axle)
    traction_to_lateral: float       # rear μ_traction / μ_lateral [-]
    roll_transfer: np.ndarray        # (2,) lateral load transfer per newton of lateral force [-]
    brake_by_wire: bool              # the balance holds the whole braking force (else friction only)
    rolling_f0: float                # [-]
    rolling_k: float                 # [s²/m²]
    wheel_radius: float              # [m]
    inverse_wheel_radius: float      # [1/m]
    final_drive: float               # [-]
    driveline_efficiency: float      # [-]
    shift_time: float                # torque interruption per upshift [s]
    upshift_speed: float             # engine speed [rad/s]
    downshift_speed: float           # [rad/s]
    rev_limit: float                 # [rad/s]
    launch_speed: float              # clutch-slip engine speed at launch [rad/s]
    speed_bound: float               # upper bound of the cornering-speed search [m/s]
    brake_front: float               # brake balance, front share [-] (of friction, or all: BBW)
    overrun_fuel_flow: float         # fuel flow with the throttle closed [kg/s]
    aero_origin: float               # aero grid origin [m/s]
    aero_inverse_step: float         # [s/m]
    lift_area: np.ndarray            # C_L A on the aero grid [m²]
    drag_area: np.ndarray            # C_D A on the aero grid [m²]
    engine_origin: float             # torque grid origin [rad/s]
    engine_inverse_step: float       # [s/rad]
    full_load_torque: np.ndarray     # on the torque grid [N·m]
    braking_torque: np.ndarray       # engine braking magnitude on the torque grid [N·m]
    fuel_speed_origin: float         # fuel map speed grid origin [rad/s]
    fuel_speed_inverse_step: float   # [s/rad]
    fuel_torque_origin: float        # fuel map torque grid origin [N·m]
    fuel_torque_inverse_step: float  # [1/(N·m)]
    fuel_flow: np.ndarray            # (n_speed, n_torque) fuel mass flow [kg/s]
    total_ratios: np.ndarray         # gear ratio × final drive per gear [-]
    equivalent_mass: np.ndarray      # per gear, Eq. (6) [kg]
    inverse_equivalent_mass: np.ndarray  # per gear [1/kg]
    transfer_gain: np.ndarray        # longitudinal load transfer per newton, per gear [-]
    inverse_transfer_gain: np.ndarray  # per gear [-] (inf where the gain is 0)
    upshift_road_speed: np.ndarray   # per gear: car speed at the upshift engine speed [m/s]
    braking_road_speed: np.ndarray   # per gear: lowest car speed it brakes in [m/s] (braking_gear)
    # ---- the hybrid power units (issue 12): the MGU-H read by the KERS pass, Straight Mode
    fuel_heating_value: float        # lower heating value of the fuel [J/kg] (nan: not given)
    mguh_share: float                # MGU-H electrical power per engine brake power [-] (0: none)
    mguh_max_power: float            # MGU-H electrical power limit [W] (0: none)
    straight_mode: bool              # the car has a Straight Mode aero set
    straight_lift_area: np.ndarray   # Straight Mode C_L A on the aero grid [m²] (Corner's if none)
    straight_drag_area: np.ndarray   # Straight Mode C_D A on the aero grid [m²] (Corner's if none)
    straight_aero_front: float       # Straight Mode front share of downforce [-]
    aero_switch_time: float          # time to switch between the aero modes [s]


class RulesRecord(NamedTuple):
    """The KERS rule limits (see :mod:`hybridlap.kers.model` for the rule sets).

    The fields after ``power_cap`` carry the power-unit rules of 2014-2025 and 2026
    (issue 12); the kernels read the first nine, ``mguh_allowed`` and ``mguh_to_mguk``
    (and :func:`rules_record <hybridlap.kers.pack.rules_record>` folds what they
    enforce into the first nine: an electrical power limit becomes ``power_limit`` at
    the motor, the deployment taper, or Overtake's, enters ``power_cap``, Overtake's
    extra recovery ``recovery_limit``, the motor torque limit the machine's own). Speed
    tables are sampled on uniform grids whose nodes hold every breakpoint of the
    rule, so that linear interpolation gives the rule exactly.
    """

    power_limit: float               # [W]
    power_at_motor: bool             # measured at the motor shaft (else at the wheels)
    release_limit: float             # per lap [J]
    release_at_store: bool           # measured out of the store (else at the wheels)
    recovery_limit: float            # per lap [J] (inf when absent)
    recovery_at_store: bool          # measured into the store (else at the wheels)
    cap_origin: float                # speed power-cap grid origin [m/s]
    cap_inverse_step: float          # [s/m]
    power_cap: np.ndarray            # propulsion power cap at the wheels against speed [W]
    # ---- the power-unit rules (issue 12)
    power_limit_electrical: float    # ERS-K electrical DC power limit, either way [W] (inf: none)
    electrical_to_mechanical: float  # fixed factor, mechanical = factor x electrical [-] (1: none)
    motor_torque_limit: float        # MGU-K torque limit [N·m] (inf: none)
    rev_limit: float                 # engine speed limit [rad/s] (inf: none)
    taper_origin: float              # taper grid origin [m/s]
    taper_inverse_step: float        # [s/m]
    deployment_taper: np.ndarray     # ERS-K electrical power to propel, against speed [W] (inf: none)
    overtake_taper: np.ndarray       # the same with Overtake selected [W] (inf: none)
    overtake_extra_recovery: float   # recovery allowed on top of recovery_limit with Overtake [J]
    fuel_limit_origin: float         # fuel-flow limit grid origin, engine speed [rad/s]
    fuel_limit_inverse_step: float   # [s/rad]
    fuel_mass_flow_limit: np.ndarray  # fuel mass flow limit against engine speed [kg/s] (inf: none)
    fuel_energy_flow_limit: np.ndarray  # fuel energy flow limit against engine speed [W] (inf: none)
    mguh_allowed: bool               # an MGU-H may be fitted
    mguh_to_mguk: bool               # the MGU-H may feed the MGU-K directly, past the store's limits
    minimum_mass: float              # car with driver, without fuel [kg] (0: none)
    race_fuel: float                 # fuel a race may use [kg] (inf: none)
    refuelling_allowed: bool         # refuelling during the race
    straight_mode_allowed: bool      # active aero Straight Mode, in the circuit's zones only
    power_reduction_rate: float      # fastest fall of the driver's power demand [W/s] (inf: none)
    power_reduction_total: float     # largest total reduction of the power demand [W] (inf: none)
    ers_power_floor: float           # lowest ERS-K electrical power while reducing [W] (-inf: none)
    full_throttle_step: float        # largest reduction at the start of full throttle [W] (inf: none)
    full_throttle_hold: float        # that reduction is held at least this long [s] (0: none)


class KersRecord(NamedTuple):
    """A KERS unit and the rules it runs under."""

    store: int                       # STORE_SUPERCAPACITOR, STORE_BATTERY or STORE_FLYWHEEL
    position: int                    # POSITION_*
    speed_ratio: float               # motor (CVT input) speed per wheel speed; E1: per engine speed [-]
    max_power: float                 # shaft power of all motors, or the CVT rating [W]
    max_torque: float                # torque of all motors [N·m] (inf for the flywheel)
    max_speed: float                 # motor speed limit [rad/s] (inf for the flywheel)
    transmission_efficiency: float   # motor ↔ wheels (E1 includes the gearbox; M1 the CVT) [-]
    capacitance: float               # [F]
    resistance: float                # supercapacitor or battery internal resistance [Ω]
    voltage_empty: float             # battery open-circuit voltage at zero stored energy [V]
    voltage_per_energy: float        # battery open-circuit voltage per stored joule [V/J]
    energy_max: float                # top of the usable window, absolute stored energy [J]
    energy_min: float                # bottom of the window [J]
    flywheel_inertia: float          # [kg·m²]
    spin_loss_torque: float          # constant part of the spin-loss torque [N·m]
    spin_loss_per_speed: float       # spin-loss torque per flywheel speed [N·m·s/rad]
    cvt_ratio_min: float             # flywheel speed / CVT input speed, lower bound [-]
    cvt_ratio_max: float             # upper bound [-]
    efficiency_origin: float         # electrical efficiency grid origin, motor speed [rad/s]
    efficiency_inverse_step: float   # [s/rad]
    efficiency: np.ndarray           # motor-generator × controller efficiency [-]
    skip_saturated: bool             # no deployment where the engine alone saturates the tyres
    harvest_spare: bool              # there, harvest the engine's force the tyres do not take
    rules: RulesRecord


class PlanRecord(NamedTuple):
    """What the driver asks of the car beyond the engine, per segment."""

    extra_force: np.ndarray          # (N,) extra traction force, inside the grip limit [N]
    request: np.ndarray              # (N,) signed KERS power asked at the wheels [W]: > 0 deploy
                                     # (inf: all allowed), < 0 harvest while driving (-inf: all)
    budget_zone: np.ndarray          # (N,) int64 index into ``budget``, -1 for none
    budget: np.ndarray               # (Z,) energy budget per zone, at the rule's release point [J]
    lift_coast: np.ndarray           # (N,) int8: 1 where the driver lifts and coasts, or (0,)
    straight_zone: np.ndarray        # (N,) int8: 1 inside a Straight Mode zone, or (0,) for none


class KersState(NamedTuple):
    """The store and the per-lap rule counters."""

    energy: float                    # stored energy, absolute [J]
    released: float                  # released this lap, at the rule's point [J]
    recovered: float                 # recovered this lap, at the rule's point [J]


class PassStart(NamedTuple):
    """Where and how a forward pass starts and stops."""

    node: int                        # first node
    speed: float                     # speed there [m/s] (capped by the envelope)
    stop_after: int                  # stop at the first envelope node at or after it (-1: no)
    join: np.ndarray                 # (N+1,) int8 envelope flags of an earlier pass, or (0,)


class Envelope(NamedTuple):
    """The limits a forward pass rides: cornering limits and the braking envelope."""

    segment_limit: np.ndarray        # (N,) steady cornering speed [m/s]
    node_cap: np.ndarray             # (N+1,) node speed caps [m/s]
    speed: np.ndarray                # (N+1,) braking envelope [m/s]
    eval_speed: np.ndarray           # (N,) speed at which the braking lap evaluated forces [m/s]
    joined: np.ndarray               # (N+1,) int8: 1 where a flying pass joined an earlier one
    lateral_force: np.ndarray        # (N,) at the evaluation speed: lateral force demand [N]
    body_load: np.ndarray            # (N,) body normal load without aero [N]
    downforce: np.ndarray            # (N,) [N]
    resistance: np.ndarray           # (N,) drag + rolling + gradient [N]
    gear: np.ndarray                 # (N,) int64 braking gear
    status: np.ndarray               # (2,) int64: the first STATUS_* met and its segment


class LapBuffers(NamedTuple):
    """What a forward pass writes, per node (N+1) or per segment (N)."""

    speed: np.ndarray                # (N+1,) [m/s]
    gear: np.ndarray                 # (N,) int64, 0 = first
    force: np.ndarray                # (N,) tyre longitudinal force [N], < 0 braking
    engine_force_available: np.ndarray  # (N,) full-load engine force [N]
    resistance: np.ndarray           # (N,) drag + rolling + gradient [N]
    mode: np.ndarray                 # (N,) int8 MODE_*
    clamped: np.ndarray              # (N+1,) int8: 1 where the pass rides the envelope
    eval_speed: np.ndarray           # (N,) speed at which the pass evaluated forces [m/s]
    aero_mode: np.ndarray            # (N,) int8: 1 where the car drove in Straight Mode


class KersBuffers(NamedTuple):
    """What the KERS pass writes besides the lap (segment arrays N, store N+1)."""

    kers_force: np.ndarray           # at the wheels [N]: > 0 deploying, < 0 harvesting
    store_energy: np.ndarray         # (N+1,) absolute stored energy [J]
    engine_brake_force: np.ndarray   # [N]
    friction_front: np.ndarray       # [N]
    friction_rear: np.ndarray        # [N]
    front_capacity: np.ndarray       # front axle braking limit [N]
    rear_capacity: np.ndarray        # rear axle braking limit [N]
    zone_spent: np.ndarray           # (Z,) energy each budgeted zone has released [J] (scratch)
    kers_mode: np.ndarray            # (N,) int8 KMODE_*: what the machine did in the segment
    part_throttle_force: np.ndarray  # (N,) of a driving harvest, the part the engine's unused
                                     # force gave (the rest cut the drive: super-clipping) [N]
    clipped: np.ndarray              # (N,) int8: 1 where the plan asked for more than allowed
    mguh_energy: np.ndarray          # (N,) electrical energy the MGU-H gave in the segment [J]


def lap_buffers(n: int) -> LapBuffers:
    """Uninitialised :class:`LapBuffers` for a lap of ``n`` segments."""
    return LapBuffers(np.empty(n + 1), np.empty(n, dtype=np.int64), np.empty(n), np.empty(n),
                      np.empty(n), np.empty(n, dtype=np.int8), np.empty(n + 1, dtype=np.int8),
                      np.empty(n), np.zeros(n, dtype=np.int8))


def kers_buffers(n: int, zones: int = 0) -> KersBuffers:
    """Zeroed :class:`KersBuffers` for a lap of ``n`` segments and ``zones`` budgets."""
    return KersBuffers(np.zeros(n), np.empty(n + 1), np.zeros(n), np.zeros(n), np.zeros(n),
                       np.zeros(n), np.zeros(n), np.zeros(zones), np.zeros(n, dtype=np.int8),
                       np.zeros(n), np.zeros(n, dtype=np.int8), np.zeros(n))


def envelope_buffers(n: int) -> Envelope:
    """Uninitialised :class:`Envelope` for a lap of ``n`` segments (no joins)."""
    return Envelope(np.empty(n), np.empty(n + 1), np.empty(n + 1), np.empty(n),
                    np.zeros(n + 1, dtype=np.int8), np.empty(n), np.empty(n), np.empty(n),
                    np.empty(n), np.empty(n, dtype=np.int64), np.zeros(2, dtype=np.int64))


class Reference(NamedTuple):
    """The merged lap a KERS pass starts from, and where the pass may copy it.

    From a node where both the pass and the merged lap sit on the envelope
    after braking, the two are the same until the pass next asks for KERS
    power: ``resume[i]`` is the node the pass may jump to from node ``i``,
    copying the merged lap and booking only its harvest (-1: no jump).
    """

    lap: LapBuffers                  # the merged lap without KERS
    resume: np.ndarray               # (N+1,) int64


NO_LIFT = np.zeros(0, dtype=np.int8)
"""The ``lift_coast`` of a plan without lift-and-coast."""

NO_STRAIGHT = np.zeros(0, dtype=np.int8)
"""The ``straight_zone`` of a plan without Straight Mode zones."""


def no_plan(n: int) -> PlanRecord:
    """The plan of a lap without KERS and without extra force."""
    return PlanRecord(np.zeros(n), np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0),
                      NO_LIFT, NO_STRAIGHT)


NO_JOIN = np.zeros(0, dtype=np.int8)
"""The ``join`` of a :class:`PassStart` that runs to the end of the lap."""


class Channels(NamedTuple):
    """The per-segment channels derived from a finished lap (N each)."""

    dt: np.ndarray                   # segment time [s]
    longitudinal_acceleration: np.ndarray  # [m/s²]
    lateral_acceleration: np.ndarray       # [m/s²]
    engine_speed: np.ndarray         # [rad/s]
    engine_torque: np.ndarray        # [N·m]
    throttle: np.ndarray             # [-]
    fuel_mass_flow: np.ndarray       # [kg/s]


def channel_buffers(n: int) -> Channels:
    """Uninitialised :class:`Channels` for a lap of ``n`` segments."""
    return Channels(*(np.empty(n) for _ in range(7)))
