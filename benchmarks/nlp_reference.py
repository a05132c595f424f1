"""An independent optimal-control reference for the 2026 energy management (issue 13).

The fixed-path minimum-time lap of the simplified 2026 car ``tests/data/f1-2026-nlp.toml``
(one gear, no shift lag, no tyre load sensitivity, one aero mode) with the ERS-K
``mguk-2026`` under the rules ``fia-2026``, written as a nonlinear programme and solved
by IPOPT through CasADi (``pip install -e ".[nlp]"``; a benchmark and test dependency
only). It models what hybridlap's quasi-steady lap kernel computes, each term read from
the kernel's own records (:func:`hybridlap.vehicle.pack.pack_car`,
:func:`hybridlap.kers.pack_kers`), so that the two can be compared:

* distance is the independent variable, on the track's segments (length ds); node
  speeds v_i (periodic: a flying lap) and, with ERS, the stored energy E_i;
* per segment, at its mid speed v_m = (v_i + v_{i+1}) / 2 as the kernel evaluates its
  forces: m_eq (v_{i+1}² − v_i²) / (2 ds) = F_x − R, F_x = F_engine + F_deploy −
  F_harvest − F_brake (the tyres' longitudinal force), R = drag + rolling resistance
  + gradient; the segment time 2 ds / (v_i + v_{i+1});
* the friction ellipse of each axle as the kernel has it: the axle loads from weight,
  curvature and downforce with the longitudinal load transfer N_r = N_r0 + B (F_x − R),
  N_f = N_f0 − B (F_x − R); each axle's longitudinal room mu S with
  S² + (w F_y / mu_y)² ≤ N² (w its share of the lateral force); traction on the rear
  only (F_x ≤ mu_t S_r); brake-by-wire braking at the balance beta on both axles
  (−F_x ≤ mu_b S_f / beta and ≤ mu_b S_r / (1 − beta)), the MGU-K's braking
  harvest within the rear's room;
* the engine's full-load force from the kernel's torque table at the engine speed of
  v_m; throttle and friction brake free between 0 and their limits;
* the MGU-K (at the wheels, signed as deployment F_d ≥ 0 and harvest F_h ≥ 0): its
  torque, its rated power at the segment's entry and exit speeds, its power at the
  clutch's launch speed below it (as the kernel's machine limit), the rule power
  over the mean speed, the fia-2026 taper at the segment's entry and exit speeds
  (the lower: its highest speed);
* the store: η_t η_e of the wheel work in and out, the battery's I²R loss at its
  open-circuit voltage, the 4 MJ window, the 8.5 MJ per-lap recharge at the store;
* modes ``qualifying`` (E_0 given, E_N anywhere in the window) and ``sustaining``
  (E_N = E_0); ``none``: the lap without ERS (the physics check).

Relaxations against the kernel (each can only make the NLP faster): engine braking on
the overrun is not modelled (the throttle can hold a zero engine torque), and the
kernel's rule-of-thumb plans (where the machine deploys or harvests) are replaced by
free controls. The NLP is a local solution of a nonconvex problem: IPOPT's, from the
kernel's lap as the starting guess.

    python benchmarks/nlp_reference.py                    # Catalunya and Spielberg, 5 m
    python benchmarks/nlp_reference.py --step 1 --tracks Catalunya
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import hybridlap as hl
from hybridlap.kers import load_kers, load_rules, pack_kers
from hybridlap.kers.plan import power_plan
from hybridlap.solver.lap import kers_car, packed

ROOT = Path(__file__).resolve().parents[1]
CAR_FILE = ROOT / "tests" / "data" / "f1-2026-nlp.toml"
"""The simplified 2026 car both solvers run."""
KERS = "mguk-2026"
RULES = "fia-2026"
MODES = ("none", "qualifying", "sustaining")

KN = 1e3
"""Force scale of the NLP's variables [N]."""
MJ = 1e6
"""Energy scale [J]."""


def simplified_car() -> hl.Car:
    """The simplified f1-2026 car (``tests/data/f1-2026-nlp.toml``)."""
    return hl.load_car(CAR_FILE)


@dataclass
class NLPResult:
    """One NLP lap.

    lap_time [s]; build_time and solve_time [s] (wall clock: the CasADi model and
    IPOPT); status IPOPT's return status; v (N+1) node speeds [m/s]; energy (N+1) stored
    energy [J] (None without ERS); deploy, harvest (N) the MGU-K's wheel forces [N];
    power (N) its signed power at the wheels over the segment's mean speed [W].
    """

    mode: str
    lap_time: float
    build_time: float
    solve_time: float
    status: str
    v: np.ndarray
    energy: np.ndarray | None = None
    deploy: np.ndarray | None = None
    harvest: np.ndarray | None = None
    power: np.ndarray | None = None
    extras: dict = field(default_factory=dict)

    @property
    def runtime(self) -> float:
        """Build and solve [s]."""
        return self.build_time + self.solve_time


def _table(name, origin, inverse_step, values):
    """A CasADi linear interpolant of a kernel table on its uniform grid (clamped at
    the ends, as :func:`hybridlap.models.interp.interp_uniform`)."""
    import casadi as ca

    values = np.asarray(values, dtype=float)
    grid = origin + np.arange(values.size) / inverse_step
    # clamping: extend the grid far beyond both ends with the end values
    grid = np.concatenate(([grid[0] - 1e4], grid, [grid[-1] + 1e4]))
    values = np.concatenate(([values[0]], values, [values[-1]]))
    return ca.interpolant(name, "linear", [grid], values)


def kernel_records(car: hl.Car, ers: bool, soc_start: float = 1.0):
    """The kernel's car record (with the ERS-K fitted when ``ers``) and its KERS record
    and initial energy [J] (None without ERS)."""
    if not ers:
        return packed(car), None, None
    layout, rules = load_kers(KERS), load_rules(RULES)
    car_k = kers_car(car, layout)
    kp = pack_kers(layout, rules, car_k, soc_start)
    return packed(car_k), kp.record, float(kp.initial_energy)


def kernel_lap(car: hl.Car, track: hl.Track, mode: str = "none", plan="everywhere",
               soc_start: float = 1.0):
    """hybridlap's own lap: without KERS for ``mode`` none, else with the ERS-K and
    ``plan`` (a plan text or a DeploymentPlan)."""
    if mode == "none":
        return hl.simulate_lap(car, track, kers="none")
    return hl.simulate_lap(car, track, kers=KERS, rules=RULES, plan=plan, initial_soc=soc_start)


def solve_nlp(car: hl.Car, track: hl.Track, mode: str = "none", soc_start: float = 1.0,
              guess=None, print_level: int = 0, tol: float = 1e-9) -> NLPResult:
    """Solve the fixed-path minimum-time lap (see the module's docstring).

    ``mode``: ``none`` (no ERS), ``qualifying`` or ``sustaining``; ``soc_start`` [0-1]
    the store's state of charge at the line; ``guess`` a LapResult whose speeds start
    IPOPT (default the kernel's lap without ERS).
    """
    import casadi as ca

    if mode not in MODES:
        raise ValueError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    t0 = time.perf_counter()
    ers = mode != "none"
    rec, krec, e0 = kernel_records(car, ers, soc_start)
    tr = track.kernel_record
    n = track.n_segments
    ds = float(tr.segment_length)
    m = rec.mass
    meq = float(rec.equivalent_mass[0])
    ratio = float(rec.total_ratios[0])
    inv_r = rec.inverse_wheel_radius
    eta_d = rec.driveline_efficiency
    wf = rec.front_weight
    af = rec.aero_front
    beta = rec.brake_front
    b_gain = float(rec.transfer_gain[0])
    mu_y = rec.mu_lateral
    mu_b = rec.mu_braking
    mu_t = rec.traction_to_lateral * mu_y[1]
    if np.any(rec.load_sensitivity != 0.0) or rec.total_ratios.size != 1 or not rec.brake_by_wire:
        raise ValueError("the NLP models a car with one gear, brake-by-wire and no tyre load "
                         "sensitivity (tests/data/f1-2026-nlp.toml)")

    lift = _table("lift", rec.aero_origin, rec.aero_inverse_step, rec.lift_area).map(n)
    drag = _table("drag", rec.aero_origin, rec.aero_inverse_step, rec.drag_area).map(n)
    torque = _table("torque", rec.engine_origin, rec.engine_inverse_step, rec.full_load_torque)
    torque_n = torque.map(n)

    # decision variables, scaled: v [m/s], forces [kN], energy [MJ]
    v = ca.MX.sym("v", n)
    fe = ca.MX.sym("fe", n)       # engine
    fb = ca.MX.sym("fb", n)       # friction brakes
    sf = ca.MX.sym("sf", n)       # front and rear longitudinal room per mu
    sr = ca.MX.sym("sr", n)
    blocks = [v, fe, fb, sf, sr]
    v1 = ca.vertcat(v[1:], v[0])              # periodic: node N is node 0
    vm = 0.5 * (v + v1)
    fy, nb, fz, resist = _segment_forces(rec, tr, vm, lift, drag, 0)
    f_engine_max = torque_n((vm * ratio * inv_r).T).T * ratio * eta_d * inv_r
    fx = KN * (fe - fb)
    if ers:
        fdep = ca.MX.sym("fdep", n)
        fhar = ca.MX.sym("fhar", n)
        energy = ca.MX.sym("E", n + 1)
        blocks += [fdep, fhar, energy]
        fx = fx + KN * (fdep - fhar)
    net = fx - resist
    nf = wf * nb + af * fz - b_gain * net
    nr = (1.0 - wf) * nb + (1.0 - af) * fz + b_gain * net
    cf = wf * fy / mu_y[0]
    cr = (1.0 - wf) * fy / mu_y[1]
    s_f, s_r = KN * sf, KN * sr
    g, lbg, ubg = [], [], []

    def add(expr, lo, hi):
        g.append(expr)
        lbg.append(np.full(expr.shape[0], lo))
        ubg.append(np.full(expr.shape[0], hi))

    add((meq * (v1 * v1 - v * v) / (2.0 * ds) - net) / KN, 0.0, 0.0)
    add(fe - f_engine_max / KN, -np.inf, 0.0)
    add((s_f * s_f + cf * cf - nf * nf) / (KN * KN * 100.0), -np.inf, 0.0)
    add((s_r * s_r + cr * cr - nr * nr) / (KN * KN * 100.0), -np.inf, 0.0)
    add((s_f - nf) / KN, -np.inf, 0.0)
    add((s_r - nr) / KN, -np.inf, 0.0)
    add((fx - mu_t * s_r) / KN, -np.inf, 0.0)
    add((-fx - mu_b[0] * s_f / beta) / KN, -np.inf, 0.0)
    add((-fx - mu_b[1] * s_r / (1.0 - beta)) / KN, -np.inf, 0.0)
    _steady_cornering(add, rec, tr, v, lift, drag, mu_y, mu_t)
    if ers:
        _ers_constraints(add, rec, krec, e0, mode, v, v1, vm, fdep, fhar, energy, s_r, mu_b, ds)
    time_lap = ca.sum1(2.0 * ds / (v + v1))

    x = ca.vertcat(*blocks)
    nlp = {"x": x, "f": time_lap, "g": ca.vertcat(*g)}
    opts = {"ipopt.print_level": print_level, "print_time": False, "ipopt.tol": tol,
            "ipopt.max_iter": 3000, "ipopt.mu_strategy": "adaptive",
            "ipopt.linear_solver": "mumps"}
    solver = ca.nlpsol("lap", "ipopt", nlp, opts)
    lbx, ubx, x0 = _bounds_and_guess(car, track, rec, krec, e0, mode, n, guess)
    t1 = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.concatenate(lbg), ubg=np.concatenate(ubg))
    t2 = time.perf_counter()
    status = solver.stats()["return_status"]
    xs = np.asarray(sol["x"]).ravel()
    vs = xs[:n]
    vn = np.append(vs, vs[0])
    lap_time = float(np.sum(2.0 * ds / (vn[:-1] + vn[1:])))
    out = NLPResult(mode, lap_time, t1 - t0, t2 - t1, status, vn)
    if ers:
        k = 5 * n
        out.deploy = xs[k:k + n] * KN
        out.harvest = xs[k + n:k + 2 * n] * KN
        out.energy = xs[k + 2 * n:k + 3 * n + 1] * MJ
        out.power = (out.deploy - out.harvest) * 0.5 * (vn[:-1] + vn[1:])
    return out


def _segment_forces(rec, tr, speed, lift, drag, shift):
    """Lateral force demand, body load, downforce and resistance [N] of each segment at
    ``speed`` (as :func:`hybridlap.solver.forces.segment_forces`); ``shift`` = 1 pairs
    node i with segment i − 1 (the one behind it), 0 with segment i."""
    m = rec.mass

    def seg(a):
        return np.roll(np.asarray(a, dtype=float), shift)

    q = 0.5 * rec.air_density * speed * speed
    fz = q * lift(speed.T).T
    nb = m * (seg(tr.normal_gravity) + speed * speed * seg(tr.curvature_normal))
    fy = m * (speed * speed * seg(tr.curvature_lateral) - seg(tr.lateral_gravity))
    resist = q * drag(speed.T).T + (rec.rolling_f0 + rec.rolling_k * speed * speed) * (nb + fz) \
        + m * seg(tr.along_gravity)
    return fy, nb, fz, resist


def _steady_cornering(add, rec, tr, v, lift, drag, mu_y, mu_t):
    """The kernel's cornering limit on the node speeds (:mod:`hybridlap.solver.cornering`):
    at each node, on both segments it joins, each axle holds its share of the lateral
    force at zero longitudinal acceleration, and the driven rear does so while it pushes
    against the resistances (R ≤ mu_t sqrt(N_r0² − (F_yr / mu_y)²), written squared: the
    resistance is positive on a road that does not fall)."""
    if np.any(np.asarray(tr.along_gravity) < 0.0):
        raise ValueError("the NLP's cornering limit assumes no downhill segment")
    wf, af = rec.front_weight, rec.aero_front
    for shift in (0, 1):
        fy, nb, fz, resist = _segment_forces(rec, tr, v, lift, drag, shift)
        nf0 = wf * nb + af * fz
        nr0 = (1.0 - wf) * nb + (1.0 - af) * fz
        cf = wf * fy / mu_y[0]
        cr = (1.0 - wf) * fy / mu_y[1]
        rt = resist / mu_t
        add((cf * cf - nf0 * nf0) / (KN * KN * 100.0), -np.inf, 0.0)
        add((rt * rt + cr * cr - nr0 * nr0) / (KN * KN * 100.0), -np.inf, 0.0)


def _ers_constraints(add, rec, krec, e0, mode, v, v1, vm, fdep, fhar, energy, s_r, mu_b, ds):
    """The MGU-K's and the store's constraints (:func:`solve_nlp`)."""
    import casadi as ca

    rules = krec.rules
    n = v.shape[0]
    inv_r = rec.inverse_wheel_radius
    ratio = float(rec.total_ratios[0])
    eta_t = krec.transmission_efficiency * rec.driveline_efficiency   # E1: through the gearbox
    eta_all = eta_t * float(krec.efficiency[0])
    if np.ptp(krec.efficiency) != 0.0:
        raise ValueError("the NLP models a machine of constant efficiency")
    per_torque = krec.speed_ratio * ratio * inv_r
    p_machine = krec.max_power
    p_rule = rules.power_limit if not rules.power_at_motor else None
    f_d, f_h = KN * fdep, KN * fhar
    # deployment: the machine's torque (and its power at the clutch's launch speed below
    # it), its rated power at the entry and exit speeds, the rule power and the taper
    # over the mean speed
    launch = rec.launch_speed / (ratio * inv_r)                      # road speed [m/s]
    torque_cap = min(krec.max_torque, p_machine / (rec.launch_speed * krec.speed_ratio))
    p_rule_d = rules.power_limit * eta_t if rules.power_at_motor else rules.power_limit
    p_rule_h = rules.power_limit / eta_t if rules.power_at_motor else rules.power_limit
    cap = _table("taper", rules.cap_origin, rules.cap_inverse_step, rules.power_cap).map(n)
    add(f_d / KN - torque_cap * per_torque * eta_t / KN, -np.inf, 0.0)
    for speed in (v, v1):
        add(f_d * speed / (p_machine * eta_t) - 1.0, -np.inf, 0.0)
        add(f_d * vm / p_rule_d - cap(speed.T).T / p_rule_d, -np.inf, 0.0)
    add(f_d * vm / p_rule_d - 1.0, -np.inf, 0.0)
    # harvest: the machine's torque, the rule's and the machine's power at the
    # segment's entry and exit speeds, the rear axle's braking room
    p_h = min(p_rule_h, p_machine / eta_t)
    add(f_h / KN - krec.max_torque * per_torque / eta_t / KN, -np.inf, 0.0)
    for speed in (v, v1):
        add(f_h * speed / p_h - 1.0, -np.inf, 0.0)
    add((f_h - mu_b[1] * s_r) / KN, -np.inf, 0.0)
    # the store: η_t η_e each way, the battery's I²R at its open-circuit voltage
    e_abs = energy * MJ
    volt = krec.voltage_empty + krec.voltage_per_energy * e_abs[:-1]
    inv_dt = (v + v1) / (2.0 * ds)
    out_t = f_d * ds / eta_all
    in_t = f_h * ds * eta_all
    loss = krec.resistance * (out_t * out_t + in_t * in_t) * inv_dt / (volt * volt)
    add((e_abs[1:] - e_abs[:-1] + out_t - in_t + loss) / MJ, 0.0, 0.0)
    if rules.recovery_at_store:
        recovered = ca.sum1(in_t)
    else:
        recovered = ca.sum1(f_h * ds)
    add(recovered / rules.recovery_limit, -np.inf, 1.0)
    if mode == "sustaining":
        add(energy[n] - energy[0], 0.0, 0.0)
    del p_rule


def _bounds_and_guess(car, track, rec, krec, e0, mode, n, guess):
    """Variable bounds and IPOPT's start (:func:`solve_nlp`): the kernel's lap without ERS."""
    lap = guess if guess is not None else kernel_lap(car, track, "none")
    v_lap = np.asarray(lap.arrays.speed)[:n] if hasattr(lap, "arrays") else np.asarray(lap.v)[:n]
    v_rev = rec.rev_limit / (rec.total_ratios[0] * rec.inverse_wheel_radius)
    nblock = 5 if mode == "none" else 7
    lbx = [np.full(n, 1.0)] + [np.zeros(n)] * 4
    ubx = [np.full(n, v_rev)] + [np.full(n, np.inf)] * 4
    x0 = [v_lap, np.full(n, 1.0), np.zeros(n), np.full(n, 5.0), np.full(n, 5.0)]
    if nblock == 7:
        lbx += [np.zeros(n), np.zeros(n), np.full(n + 1, krec.energy_min / MJ)]
        ubx += [np.full(n, np.inf), np.full(n, np.inf), np.full(n + 1, krec.energy_max / MJ)]
        lbx[-1][0] = ubx[-1][0] = e0 / MJ
        x0 += [np.zeros(n), np.zeros(n), np.full(n + 1, e0 / MJ)]
    return np.concatenate(lbx), np.concatenate(ubx), np.concatenate(x0)


def replay(car: hl.Car, track: hl.Track, result: NLPResult, soc_start: float = 1.0):
    """hybridlap's lap with the NLP's MGU-K power as the plan (a signed power request per
    segment, :func:`hybridlap.kers.plan.power_plan`): the NLP's strategy in the kernel."""
    plan = power_plan(result.power, "NLP reference")
    return kernel_lap(car, track, result.mode, plan=plan, soc_start=soc_start)
