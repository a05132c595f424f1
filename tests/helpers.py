"""Independent reference physics for the solver tests.

Everything here is written from the car's file parameters and SAE 2008-01-2964
alone: it does not call the kernel or the numba models, so that the tests
compare two separate implementations of the same equations. SI units.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from hybridlap import Car

G = 9.80665
"""Standard gravity [m/s²]."""
RPM = 2.0 * math.pi / 60.0
"""One rpm in rad/s."""

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
"""The racetrack-database folder next to the repository (may be absent)."""
BRIDGES = {"Suzuka": 1}
"""Circuits of the database that pass over themselves."""
# --------------------------------------------------------------------------- tracks

def write_circle(folder: Path, radius: float, bank_deg: float = 0.0,
                 direction: str = "left") -> Path:
    """A TOML track that is one full circle of ``radius`` [m]."""
    path = folder / f"circle_{radius:g}_{bank_deg:g}_{direction}.toml"
    path.write_text(
        f'name = "circle R{radius:g}"\n'
        "[[segment]]\n"
        'type = "arc"\n'
        f"radius_m = {radius!r}\n"
        "angle_deg = 360.0\n"
        f'direction = "{direction}"\n'
        f"bank_deg = {bank_deg!r}\n",
        encoding="utf-8")
    return path


def write_drag_strip(folder: Path, straight: float = 2500.0, radius: float = 20.0) -> Path:
    """Two long parallel straights joined by two tight 180° left hairpins.

    The lap starts at the beginning of the first straight, so that a standing
    lap is a straight-line acceleration run and the end of the straight is a
    braking run into a tight corner.
    """
    piece = ("[[segment]]\ntype = \"straight\"\nlength_m = {s!r}\n"
             "[[segment]]\ntype = \"arc\"\nradius_m = {r!r}\nangle_deg = 180.0\n"
             "direction = \"left\"\n")
    path = folder / f"strip_{straight:g}_{radius:g}.toml"
    path.write_text('name = "drag strip"\n' + 2 * piece.format(s=straight, r=radius),
                    encoding="utf-8")
    return path


# --------------------------------------------------------------------------- cars

def with_grip(car: Car, k: float) -> Car:
    """``car`` with every friction coefficient of both axles times ``k``."""
    names = ("mu_lateral", "mu_traction", "mu_braking")
    t = car.tyre
    top = {n: k * getattr(t, n) for n in names if getattr(t, n) is not None}
    axles = {a: {n: (None if getattr(getattr(t, a), n) is None else k * getattr(getattr(t, a), n))
                 for n in names} for a in ("front", "rear")}
    axles = {a: {**getattr(t, a).model_dump(), **vals} for a, vals in axles.items()}
    return car.with_changes(tyre={**top, **axles})


# --------------------------------------------------------------------------- root finding

def last_crossing(f, lo: float, hi: float, samples: int = 4000) -> float:
    """Largest x in [lo, hi] where ``f`` goes from >= 0 to < 0, by a scan and brentq.

    Returns ``inf`` when f is still >= 0 at ``hi`` and ``lo`` when it is
    already negative at ``lo``.
    """
    xs = np.linspace(lo, hi, samples + 1)
    fs = np.array([f(x) for x in xs])
    if fs[-1] >= 0.0:
        return math.inf
    ok = np.flatnonzero(fs >= 0.0)
    if ok.size == 0:
        return lo
    j = int(ok[-1])
    return brentq(f, xs[j], xs[j + 1], xtol=1e-13, rtol=4 * np.finfo(float).eps, maxiter=500)


# --------------------------------------------------------------------------- the car

class Reference:
    """The car's equations written out by hand from its file parameters."""

    def __init__(self, car: Car) -> None:
        self.car = car
        self.m = car.mass.car_with_driver_kg + car.mass.fuel_kg
        geo, aero, tyre = car.geometry, car.aero, car.tyre
        self.wf = geo.front_weight_fraction
        self.beta_f = aero.front_balance
        self.h = geo.cg_height_m
        self.wheelbase = geo.wheelbase_m
        self.r = geo.wheel_radius_m
        self.rho = aero.air_density_kgm3
        self.aero_speed = np.asarray(aero.speed_kmh, dtype=float) / 3.6
        self.cla = np.asarray(aero.lift_area_m2, dtype=float)
        self.cda = np.asarray(aero.drag_area_m2, dtype=float)
        # per axle (front, rear): a [tyre.front] / [tyre.rear] value, else the [tyre] one
        def axle(name, key):
            own = getattr(getattr(tyre, name), key)
            return getattr(tyre, key) if own is None else own
        self.mu_y = [axle(a, "mu_lateral") for a in ("front", "rear")]
        self.mu_b = [axle(a, "mu_braking") for a in ("front", "rear")]
        self.mu_x = axle("rear", "mu_traction")
        self.s = [axle(a, "load_sensitivity") for a in ("front", "rear")]
        self.fz0 = [axle(a, "nominal_load_n") for a in ("front", "rear")]
        # lateral load transfer per newton of lateral force: roll share * h / track
        rf = geo.roll_stiffness_front
        self.k_lat = [rf * geo.cg_height_m / geo.track_front_m,
                      (1.0 - rf) * geo.cg_height_m / geo.track_rear_m]
        self.balance = car.brakes.balance_front
        self.bbw = car.brakes.brake_by_wire
        self.brake_rpm = np.asarray(car.engine.speed_rpm, dtype=float)
        self.brake_nm = np.asarray(car.engine.braking_torque_nm, dtype=float)
        self.f0 = tyre.rolling_f0
        self.k_roll = tyre.rolling_k_s2m2
        gb, eng, inertia = car.gearbox, car.engine, car.inertia
        self.tau_f = gb.final_drive
        self.tau = np.asarray(gb.ratios, dtype=float) * gb.final_drive
        self.eta = gb.efficiency
        self.shift_time = gb.shift_time_s
        self.up = gb.upshift_rpm * RPM
        self.down = gb.downshift_rpm * RPM
        self.rev = eng.rev_limit_rpm * RPM
        self.launch = eng.launch_rpm * RPM
        self.torque_rpm = np.asarray(eng.speed_rpm, dtype=float)
        self.torque_nm = np.asarray(eng.full_load_torque_nm, dtype=float)
        # Eq. (6): wheels at the wheel speed, driveline at the final-drive input, engine side
        # at the engine speed
        self.meq = self.m + (inertia.wheels_kgm2 + inertia.driveline_kgm2 * self.tau_f ** 2
                             + inertia.engine_kgm2 * self.tau ** 2) / self.r ** 2

    # ---- loads
    def lift_area(self, v: float) -> float:
        return float(np.interp(v, self.aero_speed, self.cla))

    def drag_area(self, v: float) -> float:
        return float(np.interp(v, self.aero_speed, self.cda))

    def downforce(self, v: float) -> float:
        return 0.5 * self.rho * self.lift_area(v) * v * v

    def drag(self, v: float) -> float:
        return 0.5 * self.rho * self.drag_area(v) * v * v

    def mu(self, mu0: float, tyre_load: float, axle: int = 1) -> float:
        """Load-sensitive friction coefficient of one tyre of ``axle`` (0 front,
        1 rear), floored at 0.2 mu0."""
        s, fz0 = self.s[axle], self.fz0[axle]
        return max(mu0 * (1.0 + s * (tyre_load - fz0) / fz0), 0.2 * mu0)

    def tyre_loads(self, n: float, fy_car: float, axle: int) -> tuple[float, float]:
        """Outer and inner tyre loads of an axle with load ``n`` while the car
        carries the lateral force ``fy_car`` [N]: ΔN = k |F_y|, the inner tyre
        lifted (0) once ΔN reaches n/2."""
        dn = self.k_lat[axle] * abs(fy_car)
        if dn >= 0.5 * n:
            return n, 0.0
        return 0.5 * n + dn, 0.5 * n - dn

    def grip(self, mu0: float, n: float, fy_car: float, axle: int) -> float:
        """Σ μ(N_i) N_i of the axle's two tyres [N]."""
        if n <= 0.0:
            return 0.0
        return sum(self.mu(mu0, load, axle) * load for load in self.tyre_loads(n, fy_car, axle))

    def rolling(self, v: float, normal: float) -> float:
        return (self.f0 + self.k_roll * v * v) * normal

    def corner(self, v: float, radius: float, bank: float):
        """Axle loads and lateral shares on a steady circle (left, bank > 0 helps).

        Returns (N_front, N_rear, Fy_front, Fy_rear, resistance, Fy_car) [N].
        """
        body = self.m * (G * math.cos(bank) + v * v / radius * math.sin(bank))
        fy = self.m * abs(v * v / radius * math.cos(bank) - G * math.sin(bank))
        fz = self.downforce(v)
        nf = self.wf * body + self.beta_f * fz
        nr = (1.0 - self.wf) * body + (1.0 - self.beta_f) * fz
        resist = self.drag(v) + self.rolling(v, body + fz)
        return nf, nr, self.wf * fy, (1.0 - self.wf) * fy, resist, fy

    # ---- steady circle
    def axle_lateral_limit(self, radius: float, bank: float, front: bool) -> float:
        """Speed where one axle's lateral grip, Σ μ(N_i) N_i over its two tyres at
        their loads after the lateral load transfer, equals its share of the
        lateral force."""
        axle = 0 if front else 1

        def margin(v):
            nf, nr, fyf, fyr, _, fy = self.corner(v, radius, bank)
            n, fya = (nf, fyf) if front else (nr, fyr)
            return self.grip(self.mu_y[axle], n, fy, axle) - fya
        return last_crossing(margin, 1e-3, 250.0)

    def lateral_limit(self, radius: float, bank: float = 0.0) -> float:
        """Closed-form cornering limit at zero longitudinal acceleration [m/s]."""
        return min(self.axle_lateral_limit(radius, bank, True),
                   self.axle_lateral_limit(radius, bank, False))

    def rear_sustain_limit(self, radius: float, bank: float = 0.0) -> float:
        """Largest speed at which the driven rear axle can still push against the
        resistance while holding its lateral share (friction ellipse, a_x = 0)."""
        def margin(v):
            _, nr, _, fyr, resist, fy = self.corner(v, radius, bank)
            ux = resist / self.grip(self.mu_x, nr, fy, 1)
            uy = fyr / self.grip(self.mu_y[1], nr, fy, 1)
            return 1.0 - ux * ux - uy * uy
        return last_crossing(margin, 1e-3, 250.0)

    def engine_force(self, v: float, gear: int) -> float:
        """Full-load tractive force in ``gear`` (clutch slipping in first) [N]."""
        w = v * self.tau[gear] / self.r
        if gear == 0:
            w = max(w, self.launch)
        if w >= self.rev:
            return 0.0
        torque = float(np.interp(w / RPM, self.torque_rpm, self.torque_nm))
        return torque * self.tau[gear] * self.eta / self.r

    def best_engine_force(self, v: float) -> float:
        return max(self.engine_force(v, g) for g in range(self.tau.size))

    def engine_limit(self, radius: float, bank: float = 0.0) -> float:
        """Largest speed at which the engine beats the resistance on the circle."""
        return last_crossing(lambda v: self.best_engine_force(v) - self.corner(v, radius, bank)[4],
                             1.0, 200.0)

    def circle_speed(self, radius: float, bank: float = 0.0) -> tuple[float, str]:
        """Steady speed on a circle and the name of the limit that sets it."""
        limits = {"lateral grip": self.lateral_limit(radius, bank),
                  "rear friction ellipse": self.rear_sustain_limit(radius, bank),
                  "engine power": self.engine_limit(radius, bank)}
        name = min(limits, key=limits.get)
        return limits[name], name

    # ---- straight line
    def straight_resistance(self, v: float) -> float:
        return self.drag(v) + self.rolling(v, self.m * G + self.downforce(v))

    def rear_traction_limit(self, v: float, gear: int) -> float:
        """Rear-axle traction limit on a straight with longitudinal load transfer.

        Solves F = mu_x(N_r/2) N_r with N_r = (1-w_f) m g + (1-beta_f) F_down + m a_x h / L
        and a_x = (F - resistance) / m_eq.
        """
        resist = self.straight_resistance(v)
        nr0 = (1.0 - self.wf) * self.m * G + (1.0 - self.beta_f) * self.downforce(v)

        def excess(f):
            nr = nr0 + self.m * self.h * (f - resist) / (self.wheelbase * self.meq[gear])
            return self.mu(self.mu_x, 0.5 * nr, 1) * nr - f
        return brentq(excess, 0.0, 10.0 * self.m * G, xtol=1e-10, rtol=1e-14)

    def braking_band(self, g: int) -> float:
        """Lowest speed [m/s] at which the car brakes in gear ``g`` (≥ 1): the driver
        shifts down once the engine falls below the downshift speed, or as soon as the
        gear below can take the speed within the rev limit."""
        return max(self.down * self.r / self.tau[g], self.rev * self.r / self.tau[g - 1])

    def braking_gear(self, v: float) -> int:
        """Highest gear whose braking band starts below ``v``."""
        for g in range(self.tau.size - 1, 0, -1):
            if v > self.braking_band(g) * (1.0 + 1e-9):
                return g
        return 0

    def segment_meq(self, speed: np.ndarray, gear: np.ndarray, braking: np.ndarray) -> np.ndarray:
        """Equivalent mass per segment [kg]: that of its gear, except where the car
        brakes through a downshift speed inside the segment. Braking at a constant
        force, v² falls linearly with distance, so each braking gear's mass counts
        with its share of the drop in v²."""
        out = self.meq[gear].astype(float)
        for i in np.flatnonzero(braking):
            lo, hi = sorted((float(speed[i]), float(speed[i + 1])))
            if hi * hi - lo * lo <= 0.0:
                continue
            g, acc, v2 = self.braking_gear(lo), 0.0, lo * lo
            while True:
                top = hi * hi
                if g < self.tau.size - 1:
                    top = min(top, self.braking_band(g + 1) ** 2)
                acc += (top - v2) * self.meq[g]
                if top >= hi * hi:
                    break
                v2, g = top, g + 1
            out[i] = acc / (hi * hi - lo * lo)
        return out

    def acceleration_times(self, distances: list[float], rtol: float = 1e-9) -> dict:
        """Standing-start times [s] to each of ``distances`` [m] by solve_ivp.

        m_eq(g) dv/dt = min(F_engine, F_grip) - resistance, first gear with the
        clutch slipping at launch speed, an upshift when the engine reaches the
        upshift speed with the torque cut for the shift time.
        """
        goal = max(distances) + 1.0
        marks = []
        for d in distances:
            def reach(t, y, d=d):
                return y[0] - d
            marks.append(reach)

        def finish(t, y):
            return y[0] - goal
        finish.terminal = True

        def rhs_for(gear, cut):
            def rhs(t, y):
                v = y[1]
                force = 0.0 if cut else min(self.engine_force(v, gear),
                                            self.rear_traction_limit(v, gear))
                return [v, (force - self.straight_resistance(v)) / self.meq[gear]]
            return rhs

        times: dict = {}
        t, y, gear, cut = 0.0, np.array([0.0, 0.0]), 0, False
        for _ in range(4 * self.tau.size):
            events = marks + [finish]
            if cut:
                span = (t, t + self.shift_time)
            else:
                span = (t, t + 600.0)
                if gear < self.tau.size - 1:
                    def upshift(t, y, gear=gear):
                        return y[1] * self.tau[gear] / self.r - self.up
                    upshift.terminal = True
                    upshift.direction = 1
                    events.append(upshift)
            sol = solve_ivp(rhs_for(gear, cut), span, y, rtol=rtol, atol=1e-10, events=events)
            for d, hit in zip(distances, sol.t_events):
                if hit.size and d not in times:
                    times[d] = float(hit[0])
            t, y = float(sol.t[-1]), sol.y[:, -1]
            if sol.t_events[len(distances)].size:
                return times
            if cut:
                cut = False
            elif gear < self.tau.size - 1 and sol.t_events[-1].size:
                gear, cut = gear + 1, self.shift_time > 0.0
            else:
                raise AssertionError("the reference run neither shifted nor finished")
        raise AssertionError("the reference run did not finish")

    def engine_braking(self, v: float, gear: int) -> float:
        """Closed-throttle engine braking at the wheels in ``gear`` [N]:
        T_e(ω) τ / (R η)."""
        w = v * self.tau[gear] / self.r
        torque = float(np.interp(w / RPM, self.brake_rpm, self.brake_nm))
        return torque * self.tau[gear] / (self.r * self.eta)

    def straight_braking_force(self, v: float, gear: int) -> float:
        """Largest tyre braking force of the brake system on a straight at ``v`` [N].

        The friction brakes split F − E' by the balance β, engine braking
        E' in [0, E] acts on the rear; each axle brakes inside μ_b(N/2) N at its
        load with the forward transfer m a h / L of the deceleration a =
        (F + resistance) / m_eq. For each E' the front- and the rear-limited
        forces are found by brentq; the largest of their minimum over E' wins
        (with brake-by-wire the balance is of F and E' does not matter).
        """
        n = self.m * G + self.downforce(v)
        nf0 = self.wf * self.m * G + self.beta_f * self.downforce(v)
        nr0 = n - nf0
        resist = self.drag(v) + self.rolling(v, n)
        b = self.m * self.h / (self.wheelbase * self.meq[gear])
        beta = self.balance

        def loads(f):
            d = b * (f + resist)
            return nf0 + d, nr0 - d

        def cap(axle, load):
            return self.mu(self.mu_b[axle], 0.5 * load, axle) * load if load > 0.0 else 0.0

        def front_excess(f, e):
            nf, _ = loads(f)
            share = beta * f if self.bbw else beta * (f - e)
            return cap(0, nf) - share

        def rear_excess(f, e):
            _, nr = loads(f)
            share = (1.0 - beta) * f if self.bbw else (1.0 - beta) * (f - e) + e
            return cap(1, nr) - share

        top = 20.0 * self.m * G

        def root(excess, e, lo):
            # the largest F >= lo (no negative friction) with excess(F) >= 0
            if excess(lo, e) < 0.0:
                return -math.inf
            if excess(top, e) >= 0.0:
                return top
            return brentq(lambda f: excess(f, e), lo, top, xtol=1e-9, rtol=1e-14)

        def limit(e):
            lo = 0.0 if self.bbw else e
            return min(root(front_excess, e, lo), root(rear_excess, e, lo))

        if self.bbw:
            return limit(0.0)
        e_max = self.engine_braking(v, gear)
        grid = np.linspace(0.0, e_max, 41)
        values = np.array([limit(e) for e in grid])
        j = int(np.argmax(values))
        lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, grid.size - 1)]
        best = minimize_scalar(lambda e: -limit(e), bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-10 * (1.0 + e_max)})
        return max(values[j], -best.fun)

    def braking_run(self, v_from: float, v_to: float, rtol: float = 1e-10) -> tuple[float, float]:
        """Distance [m] and time [s] to brake on a straight from ``v_from`` to ``v_to``.

        m_eq(g_b(v)) dv/dt = -(F_b(v) + drag + rolling), F_b the brake system's
        largest force (:meth:`straight_braking_force`), integrated by solve_ivp
        from one braking gear change to the next.
        """
        def decel(v, gear):
            n = self.m * G + self.downforce(v)
            return self.straight_braking_force(v, gear) + self.drag(v) + self.rolling(v, n)

        t, y = 0.0, np.array([0.0, v_from])
        for _ in range(self.tau.size + 1):
            gear = self.braking_gear(y[1])

            def rhs(t, y, gear=gear):
                return [y[1], -decel(y[1], gear) / self.meq[gear]]

            def stop(t, y):
                return y[1] - v_to
            stop.terminal = True
            events = [stop]
            if gear > 0:
                v_shift = self.braking_band(gear)

                def shift(t, y, v_shift=v_shift):
                    return y[1] - v_shift
                shift.terminal = True
                events.append(shift)
            sol = solve_ivp(rhs, (t, t + 60.0), y, rtol=rtol, atol=1e-12, events=events)
            t, y = float(sol.t[-1]), sol.y[:, -1].copy()
            if sol.t_events[0].size:
                return float(y[0]), t
            y[1] = np.nextafter(y[1], 0.0)     # just below the shift speed: next gear down
        raise AssertionError("the reference braking run did not finish")


def random_signed_request(draw, n: int) -> np.ndarray:
    """A random signed MGU-K request per segment [W] for hypothesis' ``draw``: up to 8
    pieces, each ±400 kW, ±inf (all allowed) or 0, over ``n`` segments."""
    pieces = draw(st.integers(min_value=1, max_value=8))
    cuts = sorted(draw(st.lists(st.integers(0, n - 1), min_size=pieces, max_size=pieces,
                                unique=True)))
    request = np.zeros(n)
    values = st.one_of(st.floats(-400e3, 400e3), st.sampled_from([np.inf, -np.inf, 0.0]))
    for j, c in enumerate(cuts):
        request[c:cuts[j + 1] if j + 1 < len(cuts) else n] = draw(values)
    return request
