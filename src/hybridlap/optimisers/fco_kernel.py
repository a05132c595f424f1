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
  at the wheels divided by the speed, and the machine's limits. A level that
  the store or the per-lap release limit cannot supply is lowered to what
  they allow.
- **State**: the energy already released x (``bucket = "released"``, the
  paper's choice) or the store's energy above its minimum
  (``bucket = "store"``), on a grid of step ΔE: level b holds x ∈
  [b ΔE, (b + 1) ΔE). Each level keeps one partial policy with its exact
  released energy, store energy and recovered energy, so the dynamics carry
  no rounding.

Bellman recursion (forward, over stages)
----------------------------------------
With F_i(b) the least fuel of a policy over segments 0 … i−1 that ends in level b,

    F_0(b_0) = 0,
    F_{i+1}(b') = min over (b, j) with level(f_i(s_b, j)) = b' of  F_i(b) + c_i(s_b, j),

where s_b is the exact state kept at level b, f_i the segment's store and
release update and c_i its fuel. In the paper's words, "if FC_k(x_i; E_n) <
FC_m(x_i; E_n), FC_k is the best policy". The optimal policy is rebuilt
backwards from the best final level (with charge sustaining: the best final
level whose store ends at least as full as it started), following the parent
links stored at every stage.

Keeping one policy per level is exact when the policies that share a level
have the same exact state, which holds when the decisions release multiples
of ΔE; otherwise it is the usual state-grid approximation, which converges as
ΔE falls (``hybridlap study fco-grid`` shows it).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..models.interp import interp_uniform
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
    """Fuel of one segment [kg] with the engine giving ``engine_force − kers_force`` [N]."""
    f = engine_force - kers_force
    if f < 0.0:
        f = 0.0
    flow = fuel_mass_flow(omega, f * torque_per_force, p[L.FUEL_W0], p[L.FUEL_DW], p[L.FUEL_T0],
                          p[L.FUEL_DT], fuel_tab, p[L.OVERRUN_FLOW])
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
        if f > room:
            f = room
        rem = kp[L.R_RECOVERY] - recovered
        rem_f = rem / (eta * ds) if kp[L.R_RECOVERY_AT_STORE] == 1.0 else rem / ds
        if f > rem_f:
            f = rem_f
        if f < 0.0:
            f = 0.0
        terminal = f * ds * eta
        loss = _store_loss(kp, energy, terminal / dt, dt) if kp[L.K_TYPE] == 0.0 else 0.0
        if terminal > loss:
            energy += terminal - loss
        recovered += terminal if kp[L.R_RECOVERY_AT_STORE] == 1.0 else f * ds
        used = -f
    if kp[L.K_TYPE] == 1.0:
        energy -= _store_loss(kp, energy, 0.0, dt)
        if energy < 0.0:
            energy = 0.0
    return used, energy, released, recovered


@njit(cache=True, inline="always")
def _level(kp, energy, released, bucket_store, energy_step, nb):
    """State level of an exact state: its released or store energy over ΔE."""
    x = (energy - kp[L.K_E_MIN]) if bucket_store else released
    b = int(x / energy_step)
    if b < 0:
        b = 0
    if b >= nb:
        b = nb - 1
    return b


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


@njit(cache=True)
def fco_dynamic_programme(p, fuel_tab, kp, ds, kind, dt, omega, engine_force, torque_per_force,
                          f_max, eta, omega_m, energy0, n_levels_power, energy_step, bucket_store,
                          sustain, out_force):
    """Forward DP over the segments; fills ``out_force`` with the optimal KERS force [N].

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
        Grid on the store energy instead of the released energy.
    sustain : bool
        The store must end at least as full as it started.

    Returns
    -------
    (float, int, int)
        Least lap fuel [kg] (inf if no policy is feasible), the number of
        state levels and the number of states evaluated.
    """
    n = kind.shape[0]
    if bucket_store:
        span = kp[L.K_E_MAX] - kp[L.K_E_MIN]
    else:
        span = kp[L.R_RELEASE]
        if not math.isfinite(span):
            span = kp[L.K_E_MAX] - kp[L.K_E_MIN]
    nb = int(span / energy_step) + 2
    fuel = np.full(nb, INF)
    e = np.zeros(nb)
    r = np.zeros(nb)
    c = np.zeros(nb)
    fuel_n = np.empty(nb)
    e_n = np.empty(nb)
    r_n = np.empty(nb)
    c_n = np.empty(nb)
    parent = np.full((n, nb), -1, dtype=np.int32)
    force = np.zeros((n, nb))
    b0 = _level(kp, energy0, 0.0, bucket_store, energy_step, nb)
    fuel[b0] = 0.0
    e[b0] = energy0
    evaluated = 0
    for i in range(n):
        fuel_n[:] = INF
        k = kind[i]
        levels = n_levels_power if (k == KIND_TRACTION and f_max[i] > 0.0) else 1
        for b in range(nb):
            if fuel[b] == INF:
                continue
            for j in range(levels):
                if k == KIND_TRACTION:
                    request = f_max[i] * j / (levels - 1) if levels > 1 else 0.0
                else:
                    request = f_max[i]
                used, e2, r2, c2 = step_state(kp, k, ds, dt[i], f_max[i], eta[i], omega_m[i],
                                              request, e[b], r[b], c[b])
                cost = 0.0
                if k == KIND_TRACTION:
                    fk = used if used > 0.0 else 0.0
                    cost = segment_fuel(p, fuel_tab, omega[i], engine_force[i], fk,
                                        torque_per_force[i], dt[i])
                else:
                    cost = segment_fuel(p, fuel_tab, omega[i], engine_force[i], 0.0,
                                        torque_per_force[i], dt[i])
                total = fuel[b] + cost
                evaluated += 1
                b2 = _level(kp, e2, r2, bucket_store, energy_step, nb)
                if total < fuel_n[b2]:
                    fuel_n[b2] = total
                    e_n[b2] = e2
                    r_n[b2] = r2
                    c_n[b2] = c2
                    parent[i, b2] = b
                    force[i, b2] = used
        fuel, fuel_n = fuel_n, fuel
        e, e_n = e_n, e
        r, r_n = r_n, r
        c, c_n = c_n, c
    best = -1
    for b in range(nb):
        if fuel[b] == INF:
            continue
        if sustain and e[b] < energy0 - 1e-6:
            continue
        if best < 0 or fuel[b] < fuel[best]:
            best = b
    if best < 0:
        return INF, nb, evaluated
    total = fuel[best]
    b = best
    for i in range(n - 1, -1, -1):
        out_force[i] = force[i, b]
        b = parent[i, b]
    return total, nb, evaluated
