"""Property tests: every store stays inside its window and no machine exceeds its rating.

Random plans (zone shares, the longest zones, signed power plans with
lift-and-coast, a random initial state of charge, flying or standing laps) on
a sample of the 25 racing lines of the racetrack database, for every layout:
E1, E2, E3 and M1 on the 2009 car under fia-2009 or fia-2014, mguk-2019 on
f1-2019 (fia-2014) and mguk-2026 on f1-2026 (fia-2026). Every lap must hold,
from its channels alone:

* the state of charge in [0, 1] at every node, and an electrical store's
  energy inside its window; a flywheel's energy at most the window's top, and
  a segment that deploys starts above the window's bottom and ends at most its
  own spin loss below it (a flywheel, idle, coasts on below its usable window,
  where its usable energy is 0: :func:`hybridlap.models.kers.spin_down`);
* the lap's release and recovery counters within the rules' per-lap limits;
* the machine's rating at both the entry and the exit speed of every segment:
  at the wheels, deploying F v <= P_max eta_t and F <= T_max k eta_t, harvesting
  F v eta_t <= P_max and F eta_t <= T_max k (k the wheel force per shaft torque,
  eta_t the transmission efficiency), and the shaft speed within the machine's
  limit; a machine that turns with the engine (E1, the MGU-Ks) its power at the
  engine speed too (the clutch slips at a standing start); a flywheel's CVT its
  power rating.

The ratings are taken from the layout files (not from the kernel's record).
Hypothesis runs derandomized with a fixed budget.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import hybridlap as hl
from hybridlap.exceptions import InfeasibleError
from hybridlap.kers import load_kers, load_rules
from hybridlap.kers.model import FlywheelLayout
from hybridlap.kers.plan import power_plan
from hybridlap.solver.records import MODE_BRAKING
from hybridlap.units import RPM

from helpers import BRIDGES, DATABASE

RACELINES = sorted((DATABASE / "racelines").glob("*.csv"))
pytestmark = pytest.mark.skipif(len(RACELINES) < 25, reason="racetrack database not found")

TOL = 1e-9
"""Relative tolerance of the window and rating checks."""
STEP = 2.0
"""Segment length of the sampled circuits [m] (coarser than the default to keep the
budget small; the checks hold segment by segment at any step)."""

LIFT_FROM = 50.0
"""Lift-and-coast only where the lap without deployment is above this speed [m/s] at
the lift's start (a long lift from a slow corner can bring the car to rest, which the
kernel refuses with a one-line error; the few such plans left are discarded)."""

CASES = [  # (car, layout, rule sets)
    ("f1-2009", "E1", ("fia-2009", "fia-2014")),
    ("f1-2009", "E2", ("fia-2009", "fia-2014")),
    ("f1-2009", "E3", ("fia-2009", "fia-2014")),
    ("f1-2009", "M1", ("fia-2009", "fia-2014")),
    ("f1-2019", "mguk-2019", ("fia-2014",)),
    ("f1-2026", "mguk-2026", ("fia-2026",)),
]
SETTINGS = settings(max_examples=40, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.function_scoped_fixture])


@lru_cache(maxsize=None)
def track(index: int) -> hl.Track:
    path = RACELINES[index]
    return hl.load_track(path, step=STEP, bridges=BRIDGES.get(path.stem, 0))


@lru_cache(maxsize=None)
def car(name: str) -> hl.Car:
    return hl.load_car(name)


@st.composite
def plans(draw, n_zones_hint: int = 12):
    """A plan spec: a text form, zone shares, or a signed power plan of random
    blocks with lift-and-coast before a random share of the braking points."""
    kind = draw(st.sampled_from(["longest", "shares", "everywhere", "power"]))
    if kind == "longest":
        return f"longest:{draw(st.integers(1, 20))}"
    if kind == "everywhere":
        return "everywhere"
    if kind == "shares":
        k = draw(st.integers(1, 6))
        zones = draw(st.lists(st.integers(1, n_zones_hint), min_size=k, max_size=k, unique=True))
        raw = draw(st.lists(st.floats(0.0, 1.0), min_size=k, max_size=k))
        total = sum(raw)
        scale = draw(st.floats(0.2, 1.0)) / total if total > 0 else 0.0
        return ("shares", tuple(zones), tuple(r * scale for r in raw))
    blocks = draw(st.lists(st.tuples(
        st.floats(20.0, 800.0),                               # block length [m]
        st.one_of(st.floats(-2.0e5, 2.0e5), st.sampled_from([math.inf, -math.inf, 0.0]))),
        min_size=1, max_size=30))
    lift = draw(st.tuples(st.sampled_from([0.0, 0.3, 1.0]),    # share of the braking points
                          st.floats(10.0, 150.0)))              # lift length before them [m]
    return ("power", tuple(blocks), lift)


def make_plan(spec, tr: hl.Track, probe):
    """The plan ``spec`` (from :func:`plans`) on track ``tr``, with ``probe`` the lap
    without deployment: a text form (zone numbers wrapped onto the lap's traction
    zones) or a :class:`DeploymentPlan`."""
    if isinstance(spec, str):
        return spec
    if spec[0] == "shares":
        n_zones = max(int((probe.zones["kind"] == "traction").sum()), 1)
        seen, items = set(), []
        for z, s in zip(*spec[1:]):
            z = (z - 1) % n_zones + 1
            if z not in seen:
                seen.add(z)
                items.append(f"{z}={s!r}")
        return "shares:" + ",".join(items)
    _, blocks, (lift_share, lift_m) = spec
    n = tr.n_segments
    request = np.zeros(n)
    i = 0
    while i < n:
        for length, power in blocks:
            j = min(n, i + max(1, int(length / tr.step)))
            request[i:j] = power
            i = j
            if i >= n:
                break
    lift = np.zeros(n, dtype=np.int8)
    mode = np.asarray(probe.arrays.mode)
    speed = np.asarray(probe.arrays.speed)
    starts = np.flatnonzero((mode[1:] == MODE_BRAKING) & (mode[:-1] != MODE_BRAKING)) + 1
    k = int(round(lift_share * starts.size))
    back = max(1, int(lift_m / tr.step))
    for b in starts[::max(1, starts.size // k)][:k] if k else ():
        a = b - back
        a = a if a > 0 and speed[a] > LIFT_FROM and not np.any(mode[a:b] == MODE_BRAKING) else b
        lift[a:b] = 1
    return power_plan(request, "random power plan", lift_coast=lift)


def run(car_name, layout, rules, track_index, spec, soc, standing=False):
    tr = track(track_index)
    c = car(car_name)
    probe = None
    if not isinstance(spec, str):
        probe = hl.simulate_lap(c, tr, kers=layout, rules=rules, plan="none")
    plan = make_plan(spec, tr, probe)
    return hl.simulate_lap(c, tr, standing_start=standing, kers=layout, rules=rules, plan=plan,
                           initial_soc=soc)


# --------------------------------------------------------------------------- the checks

def window_violations(lap) -> list[str]:
    """Where the store leaves its window (see the module docstring)."""
    rec = lap.setup.arrays.record
    e = np.asarray(lap.kers.store_energy)
    width = rec.energy_max - rec.energy_min
    tol = TOL * width
    soc = np.asarray(lap.state_of_charge)
    out = []
    if np.any(~np.isfinite(e)):
        out.append("non-finite store energy")
    if soc.min() < -TOL or soc.max() > 1.0 + TOL:
        out.append(f"SOC outside [0, 1]: {soc.min():.3g} .. {soc.max():.3g}")
    if e.max() > rec.energy_max + tol:
        out.append(f"store above its window by {e.max() - rec.energy_max:.3g} J")
    if isinstance(lap.setup.layout, FlywheelLayout):
        # a deploying segment starts above the window's bottom, draws at most what lies
        # above it, and its own spin loss may take it below by at most that loss
        f = np.asarray(lap.kers.kers_force)
        dep = np.flatnonzero(f > 0.0)
        if dep.size and e[dep].min() <= rec.energy_min:
            out.append("a segment deploys from below the window's bottom")
        floor = rec.energy_min - spin_loss(lap.setup.layout, rec.energy_min) \
            * np.asarray(lap.arrays.dt)[dep] * (1.0 + TOL) - tol
        if dep.size and np.any(e[dep + 1] < floor):
            j = int(np.argmax(floor - e[dep + 1]))
            out.append(f"a deploying segment ends {floor[j] - e[dep[j] + 1]:.3g} J below the "
                       "window's bottom less its spin loss")
    elif e.min() < rec.energy_min - tol:
        out.append(f"store below its window by {rec.energy_min - e.min():.3g} J")
    return out


def spin_loss(layout, energy: float) -> float:
    """A flywheel's spin-loss power [W] at an absolute ``energy`` [J], P = (a + b w) w,
    from its layout file."""
    fw = layout.flywheel
    w = math.sqrt(2.0 * energy / fw.inertia_kgm2)
    return (fw.spin_loss_torque_nm + fw.spin_loss_torque_per_rads * w) * w


def coast_down(layout, energy: float, time: float) -> float:
    """A flywheel's energy [J] after coasting ``time`` [s] from ``energy`` [J]: the closed
    form of I dw/dt = -(a + b w), w(t) = (w0 + a/b) exp(-b t / I) - a/b."""
    fw = layout.flywheel
    i, a, b = fw.inertia_kgm2, fw.spin_loss_torque_nm, fw.spin_loss_torque_per_rads
    w0 = math.sqrt(2.0 * energy / i)
    w = (w0 + a / b) * math.exp(-b * time / i) - a / b
    return 0.5 * i * max(w, 0.0) ** 2


def limit_violations(lap) -> list[str]:
    """The per-lap release and recovery limits of the rules."""
    rules = lap.setup.rules
    out = []
    rel, rec = lap.kers.released, lap.kers.recovered
    if rel > rules.release_limit_kj * 1e3 * (1.0 + TOL):
        out.append(f"released {rel:.6g} J > {rules.release_limit_kj} kJ")
    lim = rules.recovery_limit_kj
    if lim is not None and math.isfinite(lim) and rec > lim * 1e3 * (1.0 + TOL) + 1e-6:
        out.append(f"recovered {rec:.6g} J > {lim} kJ")
    if rules.release_point == "wheels":
        deployed = lap.energy_by_mode()["deployed"]
        if abs(deployed - rel) > 1e-9 * max(1.0, rel):
            out.append(f"released {rel} J is not the deployed wheel work {deployed} J")
    return out


def rating(lap):
    """The machine's rating from its layout file: (P_max [W], T_max [N m] or inf, shaft
    speed limit [rad/s] or inf, eta_t [-], wheel force per shaft torque per gear [1/m]
    (shape (gears,)), shaft speed per road speed per gear [rad/m])."""
    layout = lap.setup.layout
    c = lap.car
    inv_r = 1.0 / c.geometry.wheel_radius_m
    ratios = c.total_ratios
    if isinstance(layout, FlywheelLayout):
        # the CVT's rated power; no torque or speed limit of its own here
        per = np.full(ratios.shape, layout.cvt.gear_ratio * c.gearbox.final_drive * inv_r)
        return (layout.cvt.max_power_kw * 1e3, math.inf, math.inf, layout.cvt.efficiency,
                per, per)
    m = layout.motor
    torque = min(m.max_torque_nm * m.count, lap.setup.rules.motor_torque_limit_nm)
    if layout.position == "engine":            # through the gearbox (E1, the MGU-Ks)
        per = m.speed_ratio * ratios * inv_r
        eta_t = m.transmission_efficiency * c.gearbox.efficiency
    else:                                      # speed_ratio: motor speed / wheel speed
        per = np.full(ratios.shape, m.speed_ratio * inv_r)
        eta_t = m.transmission_efficiency
    return m.max_power_kw * 1e3 * m.count, torque, m.max_speed_rpm * RPM, eta_t, per, per


def rating_violations(lap) -> list[str]:
    """Segments where the machine exceeds its rating at the entry or the exit speed."""
    p_max, t_max, w_max, eta_t, per_torque, per_speed = rating(lap)
    f = np.asarray(lap.kers.kers_force)
    v = np.asarray(lap.arrays.speed)
    g = np.asarray(lap.arrays.gear)
    k = per_torque[g]
    out = []
    dep = f > 0.0
    har = f < 0.0
    for name, vv in (("entry", v[:-1]), ("exit", v[1:])):
        # power at the wheels: deploying F v <= P eta_t; harvesting F v eta_t <= P
        p_wheel = np.where(dep, f * vv / eta_t, -f * vv * eta_t)
        for what, sel in (("deploying", dep), ("harvesting", har)):
            bad = sel & (p_wheel > p_max * (1.0 + TOL))
            if bad.any():
                i = int(np.argmax(np.where(bad, p_wheel, 0.0)))
                out.append(f"{int(bad.sum())} {what} segments over {p_max / 1e3:g} kW at their "
                           f"{name} speed, worst {p_wheel[i] / 1e3:.6g} kW at segment {i}")
        if math.isfinite(w_max):
            fast = (dep | har) & (vv * per_speed[g] > w_max * (1.0 + TOL))
            if fast.any():
                out.append(f"{int(fast.sum())} segments over the machine's speed at {name}")
    layout = lap.setup.layout
    if not isinstance(layout, FlywheelLayout) and layout.position == "engine":
        # a machine that turns with the engine, deploying: its shaft power at the engine
        # speed too (the clutch slips at a standing start, where the engine outruns the
        # wheels; in braking the channel holds the launch speed, but the clutch is closed)
        p_shaft = f / (k * eta_t) * np.asarray(lap.arrays.engine_speed) * layout.motor.speed_ratio
        bad = dep & (p_shaft > p_max * (1.0 + TOL))
        if bad.any():
            out.append(f"{int(bad.sum())} deploying segments over {p_max / 1e3:g} kW at the "
                       "engine speed")
    if math.isfinite(t_max):
        shaft_t = np.where(dep, f / (k * eta_t), -f * eta_t / k)
        bad = (dep | har) & (shaft_t > t_max * (1.0 + TOL))
        if bad.any():
            out.append(f"{int(bad.sum())} segments over {t_max:g} N m, worst "
                       f"{shaft_t.max():.6g} N m")
    return out


def check(lap) -> list[str]:
    return window_violations(lap) + limit_violations(lap) + rating_violations(lap)


# --------------------------------------------------------------------------- the tests

@pytest.mark.parametrize("car_name,layout,rule_sets", CASES, ids=[c[1] for c in CASES])
@SETTINGS
@given(data=st.data())
def test_store_window_and_machine_rating(car_name, layout, rule_sets, data):
    rules = data.draw(st.sampled_from(rule_sets), label="rules")
    index = data.draw(st.integers(0, len(RACELINES) - 1), label="circuit")
    spec = data.draw(plans(), label="plan")
    soc = data.draw(st.sampled_from([None, 0.0, 0.05, 0.5, 1.0]), label="initial_soc")
    standing = data.draw(st.booleans(), label="standing_start")
    try:
        lap = run(car_name, layout, rules, index, spec, soc, standing)
    except InfeasibleError as exc:
        # a lift-and-coast that brings the car to rest is refused (one-line error): no lap
        assume("lift-and-coast brings the car to rest" not in str(exc))
        raise
    problems = check(lap)
    assert not problems, f"{RACELINES[index].stem}: " + "; ".join(problems)


def test_checks_catch_a_store_below_its_window_and_an_overrated_machine():
    """The checks can fail: a lap whose channels are pushed outside the window, and
    past the machine's power at the exit speed, is caught."""
    tr = track(0)
    lap = hl.simulate_lap(car("f1-2009"), tr, kers="E2", rules="fia-2009", plan="longest:3")
    assert not check(lap)
    rec = lap.setup.arrays.record
    width = rec.energy_max - rec.energy_min
    lap.kers.store_energy[5] = rec.energy_min - 1e-6 * width
    assert any("below its window" in p for p in window_violations(lap))
    lap.kers.store_energy[5] = rec.energy_max + 1e-6 * width
    assert any("SOC outside" in p for p in window_violations(lap))
    assert any("above its window" in p for p in window_violations(lap))
    lap.kers.store_energy[5] = rec.energy_min
    p_max, _, _, eta_t, _, _ = rating(lap)
    i = int(np.argmax(lap.kers.kers_force))
    lap.kers.kers_force[i] = p_max * eta_t / lap.arrays.speed[i + 1] * (1.0 + 1e-6)
    assert any("exit speed" in p for p in rating_violations(lap))


def test_m1_austin_deploys_to_empty_and_stays_in_its_window():
    """The reported case: M1 under fia-2014 on Austin, the 13 longest zones, empties
    its window. Its SOC stays >= 0 (0 below the window), it deploys nothing from below
    the window's bottom, and there, idle, it goes on losing its spin losses: each idle
    segment's energy follows the closed-form coast-down."""
    path = DATABASE / "racelines" / "Austin.csv"
    lap = hl.simulate_lap(car("f1-2009"), hl.load_track(path), kers="M1", rules="fia-2014",
                          plan="longest:13")
    assert not check(lap)
    rec = lap.setup.arrays.record
    e = np.asarray(lap.kers.store_energy)
    soc = np.asarray(lap.state_of_charge)
    below = e < rec.energy_min
    assert below.sum() > 100                           # it coasts below the window
    assert np.all(soc[below] == 0.0) and soc.min() == 0.0
    assert lap.summary()["soc_end"] >= 0.0 and lap.summary()["soc_end_mj"] >= 0.0
    f = np.asarray(lap.kers.kers_force)
    idle = np.flatnonzero((f == 0.0) & below[:-1])
    assert idle.size > 100
    dt = np.asarray(lap.arrays.dt)
    expected = np.array([coast_down(lap.setup.layout, e[i], dt[i]) for i in idle])
    loss = e[idle] - expected
    assert np.all(loss > 0.0)
    np.testing.assert_allclose(e[idle + 1], expected, rtol=0.0, atol=1e-3 * loss.max())


@pytest.mark.parametrize("layout", ["E1", "E2"])
def test_fco_machine_within_its_rating(layout):
    """The FCO deploys on the lap's fixed speed profile: its machine, too, stays within its
    rated power at the highest speed of every segment (deploying and harvesting)."""
    from hybridlap.optimisers.fco import optimise_fuel

    res = optimise_fuel(car("f1-2009"), track(RACELINES.index(DATABASE / "racelines" /
                                                              "Monza.csv")),
                        kers=layout, rules="fia-2014")
    p = res.problem
    lay = p.layout
    if isinstance(lay, FlywheelLayout):
        p_max, eta_t = lay.cvt.max_power_kw * 1e3, lay.cvt.efficiency
    else:
        p_max = lay.motor.max_power_kw * 1e3 * lay.motor.count
        eta_t = lay.motor.transmission_efficiency * (
            p.car_k.gearbox.efficiency if lay.position == "engine" else 1.0)
    v = np.asarray(p.base.speed)
    f = np.asarray(res.evaluation["kers_force"])
    v_top = np.maximum(v[:-1], v[1:])
    p_wheel = np.where(f > 0.0, f * v_top / eta_t, -f * v_top * eta_t)
    assert (f > 0.0).sum() > 100 and (f < 0.0).sum() > 100
    assert p_wheel.max() <= p_max * (1.0 + TOL)
    assert p_wheel.max() >= 0.99 * p_max               # and it does use the machine fully
