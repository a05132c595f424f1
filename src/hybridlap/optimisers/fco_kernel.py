"""Dynamic programme of the fuel consumption optimiser (numba, plain arrays, SI).

Problem (SAE 2008-01-2964, "Fuel consumption optimization")
-----------------------------------------------------------
The speed profile of the lap without KERS is kept. On every traction segment
i the engine supplies the tyre force F_e,i; KERS may supply a part
F_k,i ∈ [0, F_max,i] of it instead, so the engine runs at the same speed
ω_i with the lower torque T_i = (F_e,i − F_k,i) R / (τ_i η). The lap's fuel
is Σ_i ṁ(ω_i, T_i) Δt_i. In braking segments the store harvests what the
braking-system model gives it; the store and the rules bound what can be
deployed.

Discretisation
--------------
- **Stages**: the N segments of the lap, in order.
- **Decision** on a traction segment: the KERS force on the grid
  F_k = j / (n_P − 1) · F_max,i, j = 0 … n_P − 1 (0 %, 100 % and the levels
  between), where F_max,i is the smallest of the engine force, the rule power
  at the wheels over the segment's mean speed, and the machine's limits. A
  level that the machine (a flywheel's CVT at the store's energy), the store
  (with its I²R loss) or the release limit cannot supply is lowered to what
  they allow, through the one KERS energy model of :mod:`hybridlap.models.kers`
  that the lap kernel uses too. An engine left at zero brake torque still burns the fuel of its
  own friction (the map's limit at zero torque), not the overrun flow: its
  throttle is not closed, it only carries no load.
- **State** x on a grid of step ΔE, x_b = b ΔE: the energy already released
  (``bucket = "released"``, the paper's choice; the store is then assumed
  never to bind, which holds when it holds the lap's release with margin), or
  the store's energy above its minimum (``bucket = "store"``; the release
  limit is then not a state and is checked on the result).

Bellman recursion (backward, over stages)
-----------------------------------------
With V_i(x) the least fuel from segment i to the end of the lap in state x,

    V_N(x) = 0   (with charge sustaining: a large cost per joule the store ends
                  below its start charge, so that V stays finite and
                  interpolable; a rebuilt policy that still ends short is
                  reported as infeasible),
    V_i(x_b) = min over j of  c_i(x_b, j) + V_{i+1}(f_i(x_b, j)),

where f_i is the segment's state update (release or store balance, with the
harvest of a braking segment by :func:`hybridlap.models.kers.harvest`, the
supercapacitor's I²R loss and a flywheel's spin loss) and c_i its fuel; V_{i+1} between grid points is interpolated linearly. In the paper's
words, for each admissible energy level at each segment only the best policy
is kept. The optimal policy is then rebuilt forwards from the start: at each
segment, from the exact state reached, the decision minimising
c_i + V_{i+1}(f_i) is taken and the state advanced exactly
(:func:`step_state`). Where the decisions move the state by whole grid steps
the interpolation is exact and so is the DP; otherwise it converges as ΔE
falls (``hybridlap study fco-grid`` shows it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..models import ALLOCATING, KERNEL
from ..models.interp import interp_uniform, interp_uniform_2d
from ..models.kers import (deploy_draw, deploy_energy_cap, electrical_efficiency, harvest,
                           machine_coupled, machine_limit, machine_power_at_wheels,
                           release_share, rule_power_at_wheels, spin_down,
                           terminal_energy_limit)
from ..models.powertrain import clutch_engine_speed
from ..solver.channels import braking_inputs
from ..solver.records import MODE_BRAKING, MODE_TRACTION

INF = math.inf

KIND_OTHER = 0
KIND_TRACTION = 1
KIND_BRAKING = -1


class FCOSegments(NamedTuple):
    """Per-segment data of the DP, from the merged lap without KERS (N each, SI)."""

    kind: np.ndarray                 # int64 KIND_TRACTION, KIND_BRAKING or KIND_OTHER
    dt: np.ndarray                   # segment time [s]
    engine_speed: np.ndarray         # engine speed for the fuel map [rad/s]
    engine_force: np.ndarray         # engine force of the lap without KERS [N]
    torque_per_force: np.ndarray     # engine torque per newton at the wheels [m]
    f_max: np.ndarray                # largest KERS force: rule power, machine, engine force [N]
    v_entry: np.ndarray              # entry speed [m/s]
    v_eval: np.ndarray               # speed the lap evaluated the segment's forces at [m/s]
    gear: np.ndarray                 # int64 gear
    machine_engine_speed: np.ndarray  # engine speed at v_eval (an E1 machine's) [rad/s]
    brake_force: np.ndarray          # braking: tyre braking force [N]
    engine_brake: np.ndarray         # braking: engine braking available [N]
    rear_capacity: np.ndarray        # braking: rear axle limit [N]
    deploy_efficiency: np.ndarray    # traction: store to wheels η_t η_e at the machine's speed [-]
    machine_force: np.ndarray        # traction: the machine's force while it is coupled [N]
    machine_speed: np.ndarray        # traction: motor (CVT input) speed [rad/s]


def fco_segments(n: int) -> FCOSegments:
    """Zeroed :class:`FCOSegments` for ``n`` segments."""
    return FCOSegments(np.zeros(n, dtype=np.int64), *(np.zeros(n) for _ in range(7)),
                       np.zeros(n, dtype=np.int64), *(np.zeros(n) for _ in range(7)))


@njit(**KERNEL)
def segment_fuel(car, omega, engine_force, kers_force, torque_per_force, dt):
    """Fuel of one segment [kg] with the engine giving ``engine_force − kers_force`` [N].

    A traction segment keeps its throttle open: with KERS carrying all of it
    the engine burns its friction fuel (the map at zero torque). A segment
    without engine force (braking, coasting) burns the overrun flow.
    """
    if engine_force <= 0.0:
        return car.overrun_fuel_flow * dt
    f = engine_force - kers_force
    if f < 0.0:
        f = 0.0
    flow = interp_uniform_2d(omega, f * torque_per_force, car.fuel_speed_origin,
                             car.fuel_speed_inverse_step, car.fuel_torque_origin,
                             car.fuel_torque_inverse_step, car.fuel_flow)
    return flow * dt


@njit(**KERNEL)
def step_state(car, kers, seg, i, ds, kers_force, energy, released, recovered):
    """Advance the exact store state over segment ``i``.

    On a traction segment ``kers_force`` [N] is the requested deployment; it
    is lowered to what the machine gives at the store's energy, what the store
    holds above its window (with its I²R loss over the segment) and what the
    release limit leaves. On a braking segment the harvest is the braking-
    system model's (:func:`hybridlap.models.kers.harvest`). A flywheel then
    loses its spin energy. Returns (force used [N], > 0 deploying, < 0
    harvesting; energy [J]; released [J]; recovered [J]).
    """
    kind = seg.kind[i]
    dt = seg.dt[i]
    used = 0.0
    if kind == KIND_TRACTION and kers_force > 0.0:
        # the machine's limit and efficiencies at the segment's speed were taken once
        # (segment_limits, machine_limit); only a flywheel's coupling depends on the store
        fk = seg.machine_force[i] if machine_coupled(kers, energy, seg.machine_speed[i]) else 0.0
        eta_all = seg.deploy_efficiency[i]
        f = kers_force if kers_force < fk else fk
        cap = deploy_energy_cap(kers, energy, released, eta_all) / ds
        if f > cap:
            f = cap
        if f > 0.0:
            terminal, limited = terminal_energy_limit(kers, energy, f * ds / eta_all, dt)
            if limited:
                f = terminal * eta_all / ds if terminal > 0.0 else 0.0
        if f > 0.0:
            work = f * ds
            terminal, loss = deploy_draw(kers, energy, work, eta_all, dt)
            energy -= terminal + loss
            released += release_share(kers, work, terminal)
            used = f
    elif kind == KIND_BRAKING:
        _, h_f, _, _, energy, recovered = harvest(
            car, kers, energy, recovered, seg.v_entry[i], seg.v_eval[i], seg.gear[i],
            seg.brake_force[i], seg.engine_brake[i], seg.rear_capacity[i], ds, dt)
        used = -h_f
    energy = spin_down(kers, energy, dt)
    return used, energy, released, recovered


@njit(**KERNEL)
def segment_limits(track, car, kers, lap, extra, seg):
    """Fill ``seg`` (FCOSegments) from the merged lap ``lap`` (LapBuffers) without KERS.

    Traction segments with engine force get the deployable KERS force: the
    engine force, the rule power over the segment's mean speed, the rules'
    speed cap and the machine's limits (its rated power at the segment's
    highest speed; the store full, for the flywheel's CVT: :func:`step_state`
    checks it at the store's energy). Braking segments
    get what the braking-system model needs: the tyre braking force, the
    engine braking and the rear axle's limit.
    """
    n = track.normal_gravity.shape[0]
    ds = track.segment_length
    radius = car.wheel_radius
    rules = kers.rules
    v = lap.speed
    for i in range(n):
        vm = 0.5 * (v[i] + v[i + 1])
        g = lap.gear[i]
        ve = lap.eval_speed[i]
        ratio = car.total_ratios[g]
        seg.dt[i] = 2.0 * ds / (v[i] + v[i + 1])
        seg.engine_speed[i] = clutch_engine_speed(v[i], ratio, car.inverse_wheel_radius,
                                                  car.launch_speed, g == 0)
        seg.torque_per_force[i] = radius / (ratio * car.driveline_efficiency)
        seg.v_entry[i] = v[i]
        seg.v_eval[i] = ve
        seg.gear[i] = g
        seg.machine_engine_speed[i] = clutch_engine_speed(ve, ratio, car.inverse_wheel_radius,
                                                          car.launch_speed, g == 0)
        seg.kind[i] = KIND_OTHER
        seg.engine_force[i] = 0.0
        seg.f_max[i] = 0.0
        seg.brake_force[i] = 0.0
        seg.engine_brake[i] = 0.0
        seg.rear_capacity[i] = 0.0
        seg.deploy_efficiency[i] = 1.0
        seg.machine_force[i] = 0.0
        seg.machine_speed[i] = 0.0
        fx = lap.force[i]
        if lap.mode[i] == MODE_TRACTION and fx > 0.0:
            fe = fx - extra[i]
            favail = lap.engine_force_available[i]
            if fe > favail:
                fe = favail
            if fe <= 0.0:
                continue
            seg.kind[i] = KIND_TRACTION
            seg.engine_force[i] = fe
            fm, omega_m, eta_t = machine_limit(ve, g, seg.machine_engine_speed[i], car, kers,
                                               kers.energy_max, True)
            # the machine's rated power binds at the segment's highest speed
            f_top = machine_power_at_wheels(kers, eta_t, True) / (
                v[i + 1] if v[i + 1] > v[i] else v[i])
            if f_top < fm:
                fm = f_top
            seg.machine_speed[i] = omega_m
            seg.machine_force[i] = fm
            if not machine_coupled(kers, kers.energy_max, omega_m):
                # a flywheel that a full store cannot couple here: its power, if coupled
                seg.machine_force[i] = f_top
            p_w = rule_power_at_wheels(kers, eta_t, True)
            p_cap = interp_uniform(vm, rules.cap_origin, rules.cap_inverse_step, rules.power_cap)
            if p_cap < p_w:
                p_w = p_cap
            f_rule = p_w / vm
            if f_rule < fm:
                fm = f_rule
            if fe < fm:
                fm = fe
            seg.f_max[i] = fm if fm > 0.0 else 0.0
            seg.deploy_efficiency[i] = eta_t * electrical_efficiency(kers, omega_m)
        elif fx > 0.0:
            # a braking or coasting segment onto the envelope that the resistances slow
            # more than it needs: the engine gives a little force, and burns for it
            fe = fx - extra[i]
            favail = lap.engine_force_available[i]
            if fe > favail:
                fe = favail
            seg.engine_force[i] = fe if fe > 0.0 else 0.0
        elif lap.mode[i] == MODE_BRAKING:
            seg.kind[i] = KIND_BRAKING
            _, _, fb, fe, _, cap_r, _ = braking_inputs(track, car, lap, i)
            seg.brake_force[i] = fb
            seg.engine_brake[i] = fe
            seg.rear_capacity[i] = cap_r


@njit(**KERNEL)
def harvest_capacity(car, kers, seg, ds):
    """What the braking zones of the lap could put into an empty store [J]: the
    harvest of every braking segment (:func:`hybridlap.models.kers.harvest`)
    from the bottom of the window, with no recovery limit, summed."""
    total = 0.0
    for i in range(seg.kind.shape[0]):
        if seg.kind[i] == KIND_BRAKING:
            _, _, _, _, energy, _ = harvest(car, kers, kers.energy_min, -math.inf,
                                            seg.v_entry[i], seg.v_eval[i], seg.gear[i],
                                            seg.brake_force[i], seg.engine_brake[i],
                                            seg.rear_capacity[i], ds, seg.dt[i])
            total += energy - kers.energy_min
    return total


@njit(**KERNEL)
def _state_of(kers, energy, released, bucket_store):
    """The DP state of an exact state [J]."""
    return energy - kers.energy_min if bucket_store else released


@njit(**KERNEL)
def _value_at(values, x, origin, step):
    """Linear interpolation of a value function on the state grid x_b = origin + b step.

    +inf outside the grid, and between a feasible and an infeasible point
    (except at the feasible point itself).
    """
    nb = values.shape[0]
    f = (x - origin) / step
    if f < -1e-9 or f > nb - 1 + 1e-9:
        return INF
    if f <= 0.0:
        return values[0]
    k = int(f)
    if k >= nb - 1:
        return values[nb - 1]
    w = f - k
    a = values[k]
    b = values[k + 1]
    if a == INF or b == INF:
        if w < 1e-9:
            return a
        if w > 1.0 - 1e-9:
            return b
        return INF
    return a * (1.0 - w) + b * w


SHORTFALL_PENALTY = 1e-3
"""Terminal cost of ending the lap below the start charge, with charge sustaining
[kg of fuel per J]: about ten thousand times what a joule of KERS saves, so that
the value function stays finite (and interpolates) near the feasibility boundary
while any policy that can end full does."""


@njit(**KERNEL)
def _next_value(values, i, n, x, origin, step, sustain, energy, energy0):
    """V_{i+1} at state ``x``; at the lap's end the terminal cost."""
    if i == n - 1:
        if sustain and energy < energy0:
            return SHORTFALL_PENALTY * (energy0 - energy)
        return 0.0
    return _value_at(values[i + 1], x, origin, step)


@njit(**KERNEL)
def _request(kind, f_max, j, levels):
    if kind != KIND_TRACTION or levels < 2:
        return 0.0
    if j == levels - 1:
        return f_max
    return f_max * j / (levels - 1)


@njit(**KERNEL)
def _decision(car, kers, seg, i, ds, levels, e, r, c, values, n, origin, step, bucket_store,
              sustain, energy0, price):
    """The best decision on segment ``i`` from the exact state (e, r, c) [J]:
    (value [kg], its fuel [kg], force used [N], and the state after). ``price`` [kg/J]
    is the Lagrange multiplier of the release limit (see :func:`fco_dynamic_programme`)."""
    kind = seg.kind[i]
    best = INF
    best_cost = 0.0
    best_state = (0.0, e, r, c)
    for j in range(levels):
        req = _request(kind, seg.f_max[i], j, levels)
        used, e2, r2, c2 = step_state(car, kers, seg, i, ds, req, e, r, c)
        cost = segment_fuel(car, seg.engine_speed[i], seg.engine_force[i],
                            used if used > 0.0 else 0.0, seg.torque_per_force[i], seg.dt[i])
        e_look = e2 if bucket_store else energy0
        val = cost + price * (r2 - r) + _next_value(
            values, i, n, _state_of(kers, e_look, r2, bucket_store), origin, step, sustain, e2,
            energy0)
        if val < best:
            best = val
            best_cost = cost
            best_state = (used, e2, r2, c2)
    return best, best_cost, best_state


@njit(**ALLOCATING)
def fco_dynamic_programme(car, kers, seg, ds, energy0, n_levels_power, energy_step,
                          bucket_store, sustain, out_force, price=0.0):
    """Backward DP over the segments, then the forward rebuild of the policy.

    Fills ``out_force`` with the optimal KERS force per segment [N] (> 0
    deploying, < 0 harvesting).

    With the store energy as the state the per-lap release limit is not a state; it
    is held by a price on the energy released, the Lagrange multiplier ``price``
    [kg/J]: every decision costs its fuel plus ``price`` times what it adds to the
    release, in the backward pass and in the rebuild, and
    :meth:`hybridlap.optimisers.fco.FCOProblem.solve` searches the least price
    whose policy keeps within the limit. The rebuild tracks the release exactly and
    clips at the limit, so every rebuilt policy is feasible.

    Parameters
    ----------
    car, kers : CarRecord, KersRecord
    seg : FCOSegments
        Per-segment data (:func:`segment_limits`).
    ds : float
        Segment length [m].
    energy0 : float
        Store energy at the start [J].
    n_levels_power : int
        n_P, decision levels from 0 % to 100 %.
    energy_step : float
        ΔE [J].
    bucket_store : bool
        State on the store energy instead of the released energy.
    sustain : bool
        The store must end at least as full as it started.
    price : float
        Lagrange multiplier of the release limit [kg/J] (0: none).

    Returns
    -------
    (float, float, int, int)
        The DP's value V_0 at the start [kg] (inf if infeasible), the fuel of
        the rebuilt policy [kg], the number of state levels and the number of
        (state, decision) pairs evaluated.
    """
    n = seg.kind.shape[0]
    e_min = kers.energy_min
    if bucket_store:
        span = kers.energy_max - e_min
    else:
        span = kers.rules.release_limit
        if not math.isfinite(span):
            span = kers.energy_max - e_min
    # the grid holds the start state exactly and reaches past the top of the range
    x0 = _state_of(kers, energy0, 0.0, bucket_store)
    origin = x0 - math.floor(x0 / energy_step + 1e-12) * energy_step
    nb = int(math.ceil((span - origin) / energy_step - 1e-9)) + 1
    if nb < 2:
        nb = 2
    values = np.empty((n + 1, nb))
    values[n, :] = 0.0
    evaluated = 0
    for i in range(n - 1, -1, -1):
        levels = n_levels_power if (seg.kind[i] == KIND_TRACTION and seg.f_max[i] > 0.0) else 1
        for b in range(nb):
            x = origin + b * energy_step
            if bucket_store:
                e, r = e_min + x, 0.0
            else:
                e, r = energy0, x
            best = INF
            for j in range(levels):
                req = _request(seg.kind[i], seg.f_max[i], j, levels)
                used, e2, r2, c2 = step_state(car, kers, seg, i, ds, req, e, r, 0.0)
                if not bucket_store:
                    e2 = energy0        # the store is assumed not to bind on this grid
                cost = segment_fuel(car, seg.engine_speed[i], seg.engine_force[i],
                                    used if used > 0.0 else 0.0, seg.torque_per_force[i],
                                    seg.dt[i])
                val = cost + price * (r2 - r) + _next_value(
                    values, i, n, _state_of(kers, e2, r2, bucket_store), origin, energy_step,
                    sustain and bucket_store, e2, energy0)
                evaluated += 1
                if val < best:
                    best = val
            values[i, b] = best
    value0 = _value_at(values[0], x0, origin, energy_step)
    if value0 == INF:
        return INF, INF, nb, evaluated
    # forward rebuild from the exact state
    e, r, c = energy0, 0.0, 0.0
    total = 0.0
    for i in range(n):
        levels = n_levels_power if (seg.kind[i] == KIND_TRACTION and seg.f_max[i] > 0.0) else 1
        best, best_cost, best_state = _decision(car, kers, seg, i, ds, levels, e, r, c, values, n,
                                                origin, energy_step, bucket_store, sustain,
                                                energy0, price)
        if best == INF:
            return value0, INF, nb, evaluated
        used, e, r, c = best_state
        out_force[i] = used
        total += best_cost
    if sustain and e < energy0 - 1e-6:
        return value0, INF, nb, evaluated
    return value0, total, nb, evaluated
