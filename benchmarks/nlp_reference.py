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
* the kernel's cornering limit on the node speeds (its steady speed of each segment,
  :mod:`hybridlap.solver.cornering`): at each node, on both segments it joins, each
  axle holds its share of the lateral force at zero longitudinal acceleration, the
  driven rear while it pushes against the resistances (without it the NLP was 0.17 %
  faster on Catalunya at 1 m: it carried more speed through fast corners, coasting,
  than the kernel's steady-state caps allow);
* the engine's full-load force from the kernel's torque table at the engine speed of
  v_m; throttle and friction brake free between 0 and their limits (the torque table
  and the taper, linear between their points as in the kernel, are split at their
  concave kinks into pieces, one constraint each, so that IPOPT converges);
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
the overrun is not modelled (the throttle can hold a zero engine torque), and throttle,
brake and MGU-K power are free in every segment, where the kernel and its plans have
modes: full throttle with deployment or with a harvest of at most the engine's force
(part-throttle harvesting, super-clipping), lift-and-coast (throttle closed, the
machine harvesting all it may), and braking on the envelope. The NLP may also harvest
more than the engine gives at part throttle without braking (a gentle regenerative
deceleration before a braking point), which the kernel's modes cannot: the benchmark
reports how much of its harvest it takes that way (``nlp_harvested_coasting_mj``) and the
lap of the NLP without it (``harvest_from_engine``, :func:`solve_nlp`). The
NLP is a local solution of a nonconvex problem: IPOPT's, from the kernel's lap without
ERS as the starting guess.

    python benchmarks/nlp_reference.py     # Catalunya and Spielberg: without ERS at 1 m,
                                           # with it at 5 m
    python benchmarks/nlp_reference.py --step 1 --tracks Catalunya
    python benchmarks/nlp_reference.py --no-check --plans nlp-plans   # the NLP's plan CSVs
    hybridlap lap --car tests/data/f1-2026-nlp.toml --track Catalunya --step 5 \
        --plan nlp-plans/Catalunya-qualifying.csv                      # replayed
"""

from __future__ import annotations

import argparse
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import hybridlap as hl
from hybridlap.kers import load_kers, load_rules, pack_kers
from hybridlap.kers.plan import power_plan, write_plan_csv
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
    energy [J] (None without ERS); engine, brake (N) the engine's and the friction
    brakes' forces at the wheels [N]; deploy, harvest (N) the MGU-K's wheel forces [N];
    power (N) its signed power at the wheels over the segment's mean speed [W].
    """

    mode: str
    lap_time: float
    build_time: float
    solve_time: float
    status: str
    v: np.ndarray
    energy: np.ndarray | None = None
    engine: np.ndarray | None = None
    brake: np.ndarray | None = None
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


def _pieces(values, drop=0.25, size=None):
    """Split a table (uniform grid) at its concave kinks, where the slope falls by more
    than ``drop`` times the steepest slope of the table: each piece extended linearly over
    the whole grid. Returns the pieces' tables (rows) whose least value is the table
    (checked at every grid point, or the first ``size``: the part the lap can reach),
    or the table alone when that does not hold."""
    values = np.asarray(values, dtype=float)
    slope = np.diff(values)
    fall = drop * np.max(np.abs(slope))
    kinks = [k for k in range(1, slope.size) if slope[k] < slope[k - 1] - fall]
    bounds = [0] + kinks + [values.size - 1]
    idx = np.arange(values.size)
    rows = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        row = values.copy()
        row[:a] = values[a] + (idx[:a] - a) * slope[a]
        row[b + 1:] = values[b] + (idx[b + 1:] - b) * slope[b - 1]
        rows.append(row)
    rows = np.array(rows)
    k = values.size if size is None else min(int(size), values.size)
    if len(rows) > 1 and not np.allclose(rows[:, :k].min(axis=0), values[:k], rtol=0.0,
                                         atol=1e-9):
        return values[None, :]
    return rows


def _min_table(name, origin, inverse_step, values, n, x_max=np.inf):
    """The kernel's table (linear on its uniform grid) as the pieces of :func:`_pieces`,
    each a CasADi interpolant mapped over ``n`` points: a list of f(x) for a column x
    of n values, whose least is the table up to ``x_max`` within its grid (beyond it the
    pieces go on linearly, where the kernel holds the end value: the callers stay
    inside). A bound
    y ≤ table(x) becomes one constraint per piece, so that a concave kink is the
    meeting of two smooth constraints, which IPOPT handles, rather than a jump in one's
    gradient, on which it cycles."""
    size = None if not np.isfinite(x_max) else np.floor((x_max - origin) * inverse_step) + 2
    funcs = [_table(f"{name}{j}", origin, inverse_step, row).map(n)
             for j, row in enumerate(_pieces(values, size=size))]
    return [lambda x, fn=fn: fn(x.T).T for fn in funcs]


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
              guess=None, print_level: int = 0, tol: float = 1e-9, max_iter: int = 3000,
              harvest_from_engine: bool = False) -> NLPResult:
    """Solve the fixed-path minimum-time lap (see the module's docstring).

    ``mode``: ``none`` (no ERS), ``qualifying`` or ``sustaining``; ``soc_start`` [0-1]
    the store's state of charge at the line; ``guess`` a LapResult whose speeds start
    IPOPT (default the kernel's lap without ERS). ``harvest_from_engine``: the MGU-K
    harvests at most the engine's force plus the friction brakes' (F_h ≤ F_engine +
    F_brake), which takes away the relaxation of a regenerative deceleration at part
    throttle without braking (and makes a lift-and-coast with harvest brake at twice the
    harvest, harder than the kernel's lift).
    """
    import casadi as ca

    if mode not in MODES:
        raise ValueError(f"mode {mode!r}: must be one of {', '.join(MODES)}")
    t0 = time.perf_counter()
    rec, krec, e0 = kernel_records(car, mode != "none", soc_start)
    x, time_lap, g, lbg, ubg, sizes = _programme(rec, krec, track, mode, harvest_from_engine)
    opts = {"ipopt.print_level": print_level, "print_time": False, "ipopt.tol": tol,
            "ipopt.max_iter": max_iter, "ipopt.mu_strategy": "adaptive",
            "ipopt.linear_solver": "mumps"}
    solver = ca.nlpsol("lap", "ipopt", {"x": x, "f": time_lap, "g": g}, opts)
    lbx, ubx, x0 = _bounds_and_guess(car, track, rec, krec, e0, mode, track.n_segments, guess)
    t1 = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    t2 = time.perf_counter()
    out = _result(mode, track, np.asarray(sol["x"]).ravel(), t1 - t0, t2 - t1,
                  solver.stats()["return_status"])
    gval = np.asarray(sol["g"]).ravel()
    out.extras["violation"] = np.maximum(np.maximum(lbg - gval, gval - ubg), 0.0)
    out.extras["blocks"] = np.repeat(np.arange(len(sizes)), sizes)
    return out


def _programme(rec, krec, track, mode, harvest_from_engine):
    """The NLP of :func:`solve_nlp`: its variables x (v [m/s]; engine, brake, front and
    rear room [kN]; with ERS deployment and harvest [kN] and the stored energy [MJ]),
    the lap time, the constraints g with their bounds and the sizes of g's blocks."""
    import casadi as ca

    if np.any(rec.load_sensitivity != 0.0) or rec.total_ratios.size != 1 or not rec.brake_by_wire:
        raise ValueError("the NLP models a car with one gear, brake-by-wire and no tyre load "
                         "sensitivity (tests/data/f1-2026-nlp.toml)")
    ers = mode != "none"
    tr = track.kernel_record
    n = track.n_segments
    ds = float(tr.segment_length)
    ratio = float(rec.total_ratios[0])
    inv_r = rec.inverse_wheel_radius
    lift = _table("lift", rec.aero_origin, rec.aero_inverse_step, rec.lift_area).map(n)
    drag = _table("drag", rec.aero_origin, rec.aero_inverse_step, rec.drag_area).map(n)
    # the full-load torque in pieces at its concave kinks (4,000 and 10,500 rpm: where
    # the fuel energy flow limit's slope changes)
    torque = _min_table("torque", rec.engine_origin, rec.engine_inverse_step,
                        rec.full_load_torque, n)
    v, fe, fb, sf, sr = (ca.MX.sym(name, n) for name in ("v", "fe", "fb", "sf", "sr"))
    blocks = [v, fe, fb, sf, sr]
    v1 = ca.vertcat(v[1:], v[0])              # periodic: node N is node 0
    vm = 0.5 * (v + v1)
    fx = KN * (fe - fb)
    if ers:
        fdep, fhar, energy = ca.MX.sym("fdep", n), ca.MX.sym("fhar", n), ca.MX.sym("E", n + 1)
        blocks += [fdep, fhar, energy]
        fx = fx + KN * (fdep - fhar)
    g, lbg, ubg = [], [], []

    def add(expr, lo, hi):
        g.append(expr)
        lbg.append(np.full(expr.shape[0], lo))
        ubg.append(np.full(expr.shape[0], hi))

    resist = _tyre_constraints(add, rec, tr, vm, fx, KN * sf, KN * sr, lift, drag)
    add((float(rec.equivalent_mass[0]) * (v1 * v1 - v * v) / (2.0 * ds) - (fx - resist)) / KN,
        0.0, 0.0)
    for piece in torque:
        add(fe - piece(vm * ratio * inv_r) * ratio * rec.driveline_efficiency * inv_r / KN,
            -np.inf, 0.0)
    _steady_cornering(add, rec, tr, v, lift, drag)
    if ers:
        _ers_constraints(add, rec, krec, mode, (v, v1, vm), (fdep, fhar, energy), KN * sr, ds)
        if harvest_from_engine:
            add(fhar - fe - fb, -np.inf, 0.0)
    time_lap = ca.sum1(2.0 * ds / (v + v1))
    return (ca.vertcat(*blocks), time_lap, ca.vertcat(*g), np.concatenate(lbg),
            np.concatenate(ubg), [len(b) for b in lbg])


def _tyre_constraints(add, rec, tr, vm, fx, s_f, s_r, lift, drag):
    """Each axle's friction ellipse at the segment's mid speed ``vm`` with the tyre force
    ``fx`` [N] and the axles' room per mu ``s_f``, ``s_r`` [N] (:func:`solve_nlp`);
    returns the resistance [N]."""
    wf, af, beta = rec.front_weight, rec.aero_front, rec.brake_front
    mu_y, mu_b = rec.mu_lateral, rec.mu_braking
    mu_t = rec.traction_to_lateral * mu_y[1]
    fy, nb, fz, resist = _segment_forces(rec, tr, vm, lift, drag, 0)
    net = fx - resist
    b_gain = float(rec.transfer_gain[0])
    nf = wf * nb + af * fz - b_gain * net
    nr = (1.0 - wf) * nb + (1.0 - af) * fz + b_gain * net
    cf = wf * fy / mu_y[0]
    cr = (1.0 - wf) * fy / mu_y[1]
    add((s_f * s_f + cf * cf - nf * nf) / (KN * KN * 100.0), -np.inf, 0.0)
    add((s_r * s_r + cr * cr - nr * nr) / (KN * KN * 100.0), -np.inf, 0.0)
    add((s_f - nf) / KN, -np.inf, 0.0)
    add((s_r - nr) / KN, -np.inf, 0.0)
    add((fx - mu_t * s_r) / KN, -np.inf, 0.0)                        # traction: the rear
    add((-fx - mu_b[0] * s_f / beta) / KN, -np.inf, 0.0)             # braking at the balance
    add((-fx - mu_b[1] * s_r / (1.0 - beta)) / KN, -np.inf, 0.0)
    return resist


def _result(mode, track, xs, build_time, solve_time, status) -> NLPResult:
    """The :class:`NLPResult` of the NLP's solution ``xs`` (:func:`_programme`'s x)."""
    n = track.n_segments
    ds = float(track.kernel_record.segment_length)
    vn = np.append(xs[:n], xs[0])
    lap_time = float(np.sum(2.0 * ds / (vn[:-1] + vn[1:])))
    out = NLPResult(mode, lap_time, build_time, solve_time, status, vn,
                    engine=xs[n:2 * n] * KN, brake=xs[2 * n:3 * n] * KN)
    out.extras["x"] = xs
    if mode != "none":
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


def _steady_cornering(add, rec, tr, v, lift, drag):
    """The kernel's cornering limit on the node speeds (:mod:`hybridlap.solver.cornering`):
    at each node, on both segments it joins, each axle holds its share of the lateral
    force at zero longitudinal acceleration, and the driven rear does so while it pushes
    against the resistances (R ≤ mu_t sqrt(N_r0² − (F_yr / mu_y)²), written squared: the
    resistance is positive on a road that does not fall)."""
    if np.any(np.asarray(tr.along_gravity) < 0.0):
        raise ValueError("the NLP's cornering limit assumes no downhill segment")
    wf, af = rec.front_weight, rec.aero_front
    mu_y = rec.mu_lateral
    mu_t = rec.traction_to_lateral * mu_y[1]
    for shift in (0, 1):
        fy, nb, fz, resist = _segment_forces(rec, tr, v, lift, drag, shift)
        nf0 = wf * nb + af * fz
        nr0 = (1.0 - wf) * nb + (1.0 - af) * fz
        cf = wf * fy / mu_y[0]
        cr = (1.0 - wf) * fy / mu_y[1]
        rt = resist / mu_t
        add((cf * cf - nf0 * nf0) / (KN * KN * 100.0), -np.inf, 0.0)
        add((rt * rt + cr * cr - nr0 * nr0) / (KN * KN * 100.0), -np.inf, 0.0)


def _ers_constraints(add, rec, krec, mode, speeds, controls, s_r, ds):
    """The MGU-K's and the store's constraints (:func:`solve_nlp`): ``speeds`` (v_i,
    v_{i+1}, v_m) [m/s], ``controls`` (deployment, harvest [kN], stored energy [MJ]),
    ``s_r`` the rear axle's room per mu [N]."""
    import casadi as ca

    v, v1, vm = speeds
    fdep, fhar, energy = controls
    mu_b = rec.mu_braking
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
    f_d, f_h = KN * fdep, KN * fhar
    # deployment: the machine's torque (and its power at the clutch's launch speed below
    # it), its rated power at the entry and exit speeds, the rule power and the taper
    # over the mean speed
    torque_cap = min(krec.max_torque, p_machine / (rec.launch_speed * krec.speed_ratio))
    p_rule_d = rules.power_limit * eta_t if rules.power_at_motor else rules.power_limit
    p_rule_h = rules.power_limit / eta_t if rules.power_at_motor else rules.power_limit
    # the taper (as a power at the wheels) in pieces at its knees (340 and 345 km/h)
    caps = _min_table("taper", rules.cap_origin, rules.cap_inverse_step, rules.power_cap, n,
                      rec.rev_limit / (ratio * inv_r))
    add(f_d / KN - torque_cap * per_torque * eta_t / KN, -np.inf, 0.0)
    for speed in (v, v1):
        add(f_d * speed / (p_machine * eta_t) - 1.0, -np.inf, 0.0)
        for cap in caps:
            add(f_d * vm / p_rule_d - cap(speed) / p_rule_d, -np.inf, 0.0)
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


def energy_dp(car: hl.Car, track: hl.Track, mode: str, soc_start: float):
    """hybridlap's energy DP (``hybridlap.optimisers.energy``) on the same problem, or
    None where that module is not there yet."""
    try:
        from hybridlap.optimisers.energy import EnergyProblem
    except ImportError:
        return None
    return EnergyProblem(car, track, kers=KERS, rules=RULES, mode=mode,
                         soc_start=soc_start).solve()


def physics_check(car: hl.Car, track: hl.Track) -> dict:
    """The lap without ERS: the NLP's against the kernel's (:func:`kernel_lap`)."""
    lap = kernel_lap(car, track, "none")
    nlp = solve_nlp(car, track, "none", guess=lap)
    return {"track": track.name, "step_m": float(track.kernel_record.segment_length),
            "segments": track.n_segments, "kernel_s": lap.lap_time, "nlp_s": nlp.lap_time,
            "difference_pct": 100.0 * (nlp.lap_time / lap.lap_time - 1.0),
            "kernel_runtime_s": lap.runtime, "nlp_build_s": nlp.build_time,
            "nlp_solve_s": nlp.solve_time, "nlp_status": nlp.status}


def ers_comparison(car: hl.Car, track: hl.Track, mode: str, soc_start: float,
                   dp: bool = True, plans: Path | None = None) -> dict:
    """One mode with the ERS-K: the NLP, hybridlap's simple plan ``everywhere`` (full
    deployment from the line until the store is empty, harvesting under braking), the
    kernel replaying the NLP's MGU-K power (:func:`replay`) and, when there, the DP.
    With ``plans`` (a folder), the NLP's power is written there as a plan CSV,
    ``TRACK-MODE.csv`` (the track's name, its spaces and signs as hyphens), that
    ``hybridlap lap --plan`` replays."""
    simple = kernel_lap(car, track, mode, plan="everywhere", soc_start=soc_start)
    nlp = solve_nlp(car, track, mode, soc_start=soc_start)
    again = replay(car, track, nlp, soc_start)
    if plans is not None:
        plans.mkdir(parents=True, exist_ok=True)
        write_plan_csv(power_plan(nlp.power, "NLP reference"), track.distance,
                       plans / f"{re.sub(r'[^A-Za-z0-9]+', '-', track.name)}-{mode}.csv")
    ds = float(track.kernel_record.segment_length)
    # harvesting more than the engine gives without braking: outside the kernel's modes
    # (forces below 10 N count as none)
    coasting = (nlp.harvest > nlp.engine + 10.0) & (nlp.brake <= 10.0)
    row = {"track": track.name, "step_m": ds, "mode": mode, "soc_start": soc_start,
           "nlp_s": nlp.lap_time, "nlp_build_s": nlp.build_time, "nlp_solve_s": nlp.solve_time,
           "nlp_status": nlp.status,
           "nlp_deployed_mj": float(np.sum(nlp.deploy) * ds / MJ),
           "nlp_harvested_mj": float(np.sum(nlp.harvest) * ds / MJ),
           "nlp_soc_end_mj": float(nlp.energy[-1] / MJ),
           "nlp_harvested_coasting_mj": float(np.sum(nlp.harvest[coasting]) * ds / MJ),
           "everywhere_runtime_s": simple.runtime,
           "everywhere_s": simple.lap_time,
           "everywhere_soc_end_mj": float(simple.kers.store_energy[-1] / MJ),
           "replay_s": again.lap_time,
           "replay_soc_end_mj": float(again.kers.store_energy[-1] / MJ)}
    tight = solve_nlp(car, track, mode, soc_start=soc_start, harvest_from_engine=True)
    row.update({"nlp_harvest_from_engine_s": tight.lap_time,
                "nlp_harvest_from_engine_solve_s": tight.solve_time,
                "nlp_harvest_from_engine_status": tight.status})
    result = energy_dp(car, track, mode, soc_start) if dp else None
    if result is not None:
        row.update({"dp_s": result.lap_time, "dp_runtime_s": result.runtime,
                    "dp_minus_nlp_pct": 100.0 * (result.lap_time / nlp.lap_time - 1.0)})
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracks", nargs="+", default=["Catalunya", "Spielberg"])
    parser.add_argument("--step", type=float, default=5.0,
                        help="segment length of the ERS comparison [m] (default 5)")
    parser.add_argument("--check-step", type=float, default=1.0,
                        help="segment length of the check without ERS [m] (default 1)")
    parser.add_argument("--soc-qualifying", type=float, default=1.0)
    parser.add_argument("--soc-sustaining", type=float, default=0.5)
    parser.add_argument("--no-dp", action="store_true", help="leave the energy DP out")
    parser.add_argument("--no-check", action="store_true", help="leave the check without ERS out")
    parser.add_argument("--json", type=Path, help="write the rows to this file")
    parser.add_argument("--plans", type=Path, metavar="DIR",
                        help="write the NLP's MGU-K power as plan CSVs (for hybridlap lap "
                             "--plan) to this folder")
    args = parser.parse_args(argv)
    import json

    car = simplified_car()
    rows = {"physics": [], "ers": []}
    for name in [] if args.no_check else args.tracks:
        track = hl.load_track(name, step=args.check_step)
        row = physics_check(car, track)
        rows["physics"].append(row)
        print(f"{name} without ERS at {row['step_m']:g} m: kernel {row['kernel_s']:.4f} s, "
              f"NLP {row['nlp_s']:.4f} s ({row['difference_pct']:+.4f} %), NLP build "
              f"{row['nlp_build_s']:.2f} s + solve {row['nlp_solve_s']:.2f} s "
              f"({row['nlp_status']})", flush=True)
    for name in args.tracks:
        track = hl.load_track(name, step=args.step)
        for mode, soc in (("qualifying", args.soc_qualifying),
                          ("sustaining", args.soc_sustaining)):
            row = ers_comparison(car, track, mode, soc, dp=not args.no_dp, plans=args.plans)
            rows["ers"].append(row)
            dp = ", DP not available"
            if "dp_s" in row:
                dp = (f", DP {row['dp_s']:.4f} s in {row['dp_runtime_s']:.2f} s "
                      f"({row['dp_minus_nlp_pct']:+.4f} %)")
            print(f"{name} {mode} (SoC {soc:g}) at {row['step_m']:g} m: NLP {row['nlp_s']:.4f} s "
                  f"(build {row['nlp_build_s']:.2f} s + solve {row['nlp_solve_s']:.2f} s, "
                  f"{row['nlp_status']}; deployed {row['nlp_deployed_mj']:.3f} MJ, harvested "
                  f"{row['nlp_harvested_mj']:.3f} MJ at the wheels ("
                  f"{row['nlp_harvested_coasting_mj']:.3f} MJ of it coasting), ends at "
                  f"{row['nlp_soc_end_mj']:.3f} MJ); kernel 'everywhere' "
                  f"{row['everywhere_s']:.4f} s in {row['everywhere_runtime_s'] * 1e3:.1f} ms "
                  f"(ends at {row['everywhere_soc_end_mj']:.3f} MJ);"
                  f" kernel replaying the NLP's power {row['replay_s']:.4f} s (ends at "
                  f"{row['replay_soc_end_mj']:.3f} MJ); NLP harvesting at most the engine's "
                  f"and the brakes' force {row['nlp_harvest_from_engine_s']:.4f} s (solve "
                  f"{row['nlp_harvest_from_engine_solve_s']:.2f} s, "
                  f"{row['nlp_harvest_from_engine_status']}){dp}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
