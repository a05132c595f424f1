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
  level that the store or the release limit cannot supply is lowered to what
  they allow. An engine left at zero brake torque still burns the fuel of its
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
harvest of a braking segment and the supercapacitor's I²R loss) and c_i its
fuel; V_{i+1} between grid points is interpolated linearly. In the paper's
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

import numpy as np
from numba import njit

from ..models.interp import interp_uniform, interp_uniform_2d
from ..models.kers import (cvt_can_transfer, flywheel_speed, flywheel_spin_loss,
                           supercapacitor_loss, supercapacitor_voltage)
from ..models.powertrain import clutch_engine_speed, fuel_mass_flow
from ..solver import layout as L
from ..solver.kernel import engine_brake_force, kers_machine, rule_power_at_wheels

INF = math.inf

KIND_OTHER = 0
KIND_TRACTION = 1
KIND_BRAKING = -1


@njit(cache=True)
def _store_loss(kp, energy, terminal_power, dt):
    """Store loss over a segment [J]: I²R for a supercapacitor, spin losses for a flywheel."""
    if kp[L.K_TYPE] == 0.0:
        v = supercapacitor_voltage(energy, kp[L.K_CAPACITANCE])
        return supercapacitor_loss(terminal_power, v, kp[L.K_RESISTANCE]) * dt
    w = flywheel_speed(energy, kp[L.K_FLY_INERTIA])
    return flywheel_spin_loss(w, kp[L.K_FLY_LOSS_A], kp[L.K_FLY_LOSS_B]) * dt


@njit(cache=True)
def segment_fuel(p, fuel_tab, omega, engine_force, kers_force, torque_per_force, dt):
    """Fuel of one segment [kg] with the engine giving ``engine_force − kers_force`` [N].

    A traction segment keeps its throttle open: with KERS carrying all of it
    the engine burns its friction fuel (the map at zero torque). A segment
    without engine force (braking, coasting) burns the overrun flow.
    """
    if engine_force <= 0.0:
        return p[L.OVERRUN_FLOW] * dt
    f = engine_force - kers_force
    if f < 0.0:
        f = 0.0
    flow = interp_uniform_2d(omega, f * torque_per_force, p[L.FUEL_W0], p[L.FUEL_DW],
                             p[L.FUEL_T0], p[L.FUEL_DT], fuel_tab)
    return flow * dt


@njit(cache=True)
def step_state(kp, kind, ds, dt, f_max, eta, omega_m, kers_force, energy, released, recovered):
    """Advance the exact store state over one segment.

    On a traction segment ``kers_force`` [N] is the requested deployment and is
    lowered to what the store and the release limit allow; on a braking
    segment the harvest is what the machine, the store's room and the recovery
    limit allow (``f_max`` is the machine and rule limit there). Returns
    (force used [N], energy [J], released [J], recovered [J]). ``omega_m`` is
    the motor (flywheel: CVT input) speed [rad/s].
    """
    e_min = kp[L.K_E_MIN]
    e_max = kp[L.K_E_MAX]
    at_store = kp[L.R_RELEASE_AT_STORE] == 1.0
    used = 0.0
    if kp[L.K_TYPE] == 1.0 and not cvt_can_transfer(flywheel_speed(energy, kp[L.K_FLY_INERTIA]),
                                                    omega_m, kp[L.K_CVT_RMIN], kp[L.K_CVT_RMAX]):
        kers_force = 0.0     # the CVT cannot couple the flywheel at this speed
        f_max = 0.0
    if kind == KIND_TRACTION and kers_force > 0.0:
        f = kers_force
        rem = kp[L.R_RELEASE] - released
        cap = (rem * eta if at_store else rem) / ds
        if f > cap:
            f = cap
        if f < 0.0:
            f = 0.0
        terminal = f * ds / eta
        loss = _store_loss(kp, energy, terminal / dt, dt) if kp[L.K_TYPE] == 0.0 else 0.0
        avail = energy - e_min
        if terminal + loss > avail:
            scale = avail / (terminal + loss) if terminal + loss > 0.0 else 0.0
            if scale < 0.0:
                scale = 0.0
            f *= scale
            terminal = f * ds / eta
            loss = _store_loss(kp, energy, terminal / dt, dt) if kp[L.K_TYPE] == 0.0 else 0.0
        energy -= terminal + loss
        released += terminal if at_store else f * ds
        used = f
    elif kind == KIND_BRAKING and f_max > 0.0:
        f = f_max
        room = (e_max - energy) / (eta * ds)
        full = f >= room
        if full:
            f = room
        rem = kp[L.R_RECOVERY] - recovered
        rem_f = rem / (eta * ds) if kp[L.R_RECOVERY_AT_STORE] == 1.0 else rem / ds
        if f > rem_f:
            f = rem_f
        if f < 0.0:
            f = 0.0
        terminal = f * ds * eta
        loss = _store_loss(kp, energy, terminal / dt, dt) if kp[L.K_TYPE] == 0.0 else 0.0
        if full and f == room:
            energy = e_max      # the controller charges to full, its own loss included
        elif terminal > loss:
            energy += terminal - loss
        recovered += terminal if kp[L.R_RECOVERY_AT_STORE] == 1.0 else f * ds
        used = -f
    if kp[L.K_TYPE] == 1.0:
        energy -= _store_loss(kp, energy, 0.0, dt)
        if energy < 0.0:
            energy = 0.0
    return used, energy, released, recovered


@njit(cache=True)
def segment_limits(p, kp, eff_tab, ebrake_tab, cap_tab, total_ratios, ds, v, v_eval, gear, mode,
                   fx, favail, extra, out_kind, out_engine_force, out_fmax, out_eta, out_omega_m):
    """Per-segment data of the DP from the merged lap without KERS.

    Traction segments with engine force get the deployable KERS force
    (engine force, rule power over the segment's mean speed, speed cap,
    machine limits); braking segments the harvestable force (tyre braking
    force less engine braking, rule power, machine limits).
    """
    n = fx.shape[0]
    radius = p[L.WHEEL_RADIUS]
    for i in range(n):
        vm = 0.5 * (v[i] + v[i + 1])
        g = gear[i]
        ve = v_eval[i]
        w_engine = clutch_engine_speed(ve, total_ratios[g], radius, p[L.LAUNCH_SPEED], g == 0)
        out_kind[i] = KIND_OTHER
        out_engine_force[i] = 0.0
        out_fmax[i] = 0.0
        out_eta[i] = 1.0
        out_omega_m[i] = 0.0
        if mode[i] == L.MODE_TRACTION and fx[i] > 0.0:
            fe = fx[i] - extra[i]
            if fe > favail[i]:
                fe = favail[i]
            if fe <= 0.0:
                continue
            out_kind[i] = KIND_TRACTION
            out_engine_force[i] = fe
            fm, omega_m, eta_t = kers_machine(ve, g, w_engine, p, kp, total_ratios, kp[L.K_E_MAX],
                                              True)
            p_w = rule_power_at_wheels(kp, eta_t, True)
            p_cap = interp_uniform(vm, kp[L.R_CAP_V0], kp[L.R_CAP_DV], cap_tab)
            if p_cap < p_w:
                p_w = p_cap
            f_rule = p_w / vm
            if f_rule < fm:
                fm = f_rule
            if fe < fm:
                fm = fe
            out_fmax[i] = fm if fm > 0.0 else 0.0
            out_eta[i] = eta_t * interp_uniform(omega_m, kp[L.K_EFF_W0], kp[L.K_EFF_DW], eff_tab)
            out_omega_m[i] = omega_m
        elif mode[i] == L.MODE_BRAKING:
            out_kind[i] = KIND_BRAKING
            fb = -fx[i]
            fe = engine_brake_force(ve, g, p, ebrake_tab, total_ratios)
            rest = fb - fe if fb > fe else 0.0
            fm, omega_m, eta_t = kers_machine(ve, g, ve * total_ratios[g] / radius, p, kp,
                                              total_ratios, kp[L.K_E_MAX], False)
            f_rule = rule_power_at_wheels(kp, eta_t, False) / vm
            if f_rule < fm:
                fm = f_rule
            if rest < fm:
                fm = rest
            out_fmax[i] = fm if fm > 0.0 else 0.0
            out_eta[i] = eta_t * interp_uniform(omega_m, kp[L.K_EFF_W0], kp[L.K_EFF_DW], eff_tab)
            out_omega_m[i] = omega_m


@njit(cache=True, inline="always")
def _state_of(kp, energy, released, bucket_store):
    """The DP state of an exact state [J]."""
    return energy - kp[L.K_E_MIN] if bucket_store else released


@njit(cache=True, inline="always")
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


@njit(cache=True, inline="always")
def _next_value(values, i, n, x, origin, step, sustain, energy, energy0):
    """V_{i+1} at state ``x``; at the lap's end the terminal cost."""
    if i == n - 1:
        if sustain and energy < energy0:
            return SHORTFALL_PENALTY * (energy0 - energy)
        return 0.0
    return _value_at(values[i + 1], x, origin, step)


@njit(cache=True, inline="always")
def _request(kind, f_max, j, levels):
    if kind != KIND_TRACTION or levels < 2:
        return f_max if kind == KIND_BRAKING else 0.0
    if j == levels - 1:
        return f_max
    return f_max * j / (levels - 1)


@njit(cache=True)
def fco_dynamic_programme(p, fuel_tab, kp, ds, kind, dt, omega, engine_force, torque_per_force,
                          f_max, eta, omega_m, energy0, n_levels_power, energy_step, bucket_store,
                          sustain, out_force):
    """Backward DP over the segments, then the forward rebuild of the policy.

    Fills ``out_force`` with the optimal KERS force per segment [N] (> 0
    deploying, < 0 harvesting).

    Parameters
    ----------
    p, fuel_tab : tuple, ndarray
        Car parameters and fuel map (see :mod:`hybridlap.solver.layout`).
    kp : tuple
        KERS parameters.
    ds : float
        Segment length [m].
    kind : ndarray of int64, shape (N,)
        KIND_TRACTION, KIND_BRAKING or KIND_OTHER per segment.
    dt, omega, engine_force, torque_per_force : ndarray, shape (N,)
        Segment time [s], engine speed [rad/s], engine force of the lap without
        KERS [N] and engine torque per newton at the wheels [m].
    f_max, eta, omega_m : ndarray, shape (N,)
        KERS force limit from the rules and the machine [N], the
        shaft-to-store efficiency η_t η_e [-] and the motor (CVT input) speed
        [rad/s] per segment.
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

    Returns
    -------
    (float, float, int, int)
        The DP's value V_0 at the start [kg] (inf if infeasible), the fuel of
        the rebuilt policy [kg], the number of state levels and the number of
        (state, decision) pairs evaluated.
    """
    n = kind.shape[0]
    e_min = kp[L.K_E_MIN]
    if bucket_store:
        span = kp[L.K_E_MAX] - e_min
    else:
        span = kp[L.R_RELEASE]
        if not math.isfinite(span):
            span = kp[L.K_E_MAX] - e_min
    # the grid holds the start state exactly and reaches past the top of the range
    x0 = _state_of(kp, energy0, 0.0, bucket_store)
    origin = x0 - math.floor(x0 / energy_step + 1e-12) * energy_step
    nb = int(math.ceil((span - origin) / energy_step - 1e-9)) + 1
    if nb < 2:
        nb = 2
    values = np.empty((n + 1, nb))
    values[n, :] = 0.0
    evaluated = 0
    for i in range(n - 1, -1, -1):
        k = kind[i]
        levels = n_levels_power if (k == KIND_TRACTION and f_max[i] > 0.0) else 1
        for b in range(nb):
            x = origin + b * energy_step
            if bucket_store:
                e, r = e_min + x, 0.0
            else:
                e, r = energy0, x
            best = INF
            for j in range(levels):
                req = _request(k, f_max[i], j, levels)
                used, e2, r2, c2 = step_state(kp, k, ds, dt[i], f_max[i], eta[i], omega_m[i],
                                              req, e, r, 0.0)
                if not bucket_store:
                    e2 = energy0        # the store is assumed not to bind on this grid
                cost = segment_fuel(p, fuel_tab, omega[i], engine_force[i],
                                    used if used > 0.0 else 0.0, torque_per_force[i], dt[i])
                val = cost + _next_value(values, i, n, _state_of(kp, e2, r2, bucket_store),
                                         origin, energy_step, sustain and bucket_store, e2,
                                         energy0)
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
        k = kind[i]
        levels = n_levels_power if (k == KIND_TRACTION and f_max[i] > 0.0) else 1
        best = INF
        best_state = (0.0, e, r, c)
        best_cost = 0.0
        for j in range(levels):
            req = _request(k, f_max[i], j, levels)
            used, e2, r2, c2 = step_state(kp, k, ds, dt[i], f_max[i], eta[i], omega_m[i], req,
                                          e, r, c)
            cost = segment_fuel(p, fuel_tab, omega[i], engine_force[i],
                                used if used > 0.0 else 0.0, torque_per_force[i], dt[i])
            e_look = e2 if bucket_store else energy0
            val = cost + _next_value(values, i, n, _state_of(kp, e_look, r2, bucket_store),
                                     origin, energy_step, sustain, e2, energy0)
            if val < best:
                best = val
                best_state = (used, e2, r2, c2)
                best_cost = cost
        if best == INF:
            return value0, INF, nb, evaluated
        used, e, r, c = best_state
        out_force[i] = used
        total += best_cost
    if sustain and e < energy0 - 1e-6:
        return value0, INF, nb, evaluated
    return value0, total, nb, evaluated
