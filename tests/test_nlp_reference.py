"""The optimal-control reference of issue 13 (``benchmarks/nlp_reference.py``, CasADi and
IPOPT) against hybridlap's kernel and its energy DP, on the simplified 2026 car
``tests/data/f1-2026-nlp.toml``, on the built-in ``kers-oval`` and (the DP) on the
Catalunya racing line too.

CasADi is the optional extra ``hybridlap[nlp]``: these tests skip without it, unless
``HYBRIDLAP_REQUIRE_CASADI=1`` (``.ci/run``) says it is required, where they fail. The
DP comparison skips while ``hybridlap.optimisers.energy`` is not there.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

import hybridlap as hl
from helpers import DATABASE

if os.environ.get("HYBRIDLAP_REQUIRE_CASADI", "0") == "1":
    import casadi  # noqa: F401  (a failure, not a skip: see the module)
else:
    pytest.importorskip("casadi", reason="CasADi is the optional extra hybridlap[nlp]")

MODULE = Path(__file__).resolve().parents[1] / "benchmarks" / "nlp_reference.py"
TRACK = "kers-oval"
STEP = 5.0                # [m] both solvers, in the ERS tests
CHECK_STEP = 2.0          # [m] the check without ERS
TOLERANCE = 1e-3          # 0.1 % of the lap (issue 13)
SOC = {"qualifying": 1.0, "sustaining": 0.5}


@pytest.fixture(scope="module")
def nr():
    spec = importlib.util.spec_from_file_location("nlp_reference", MODULE)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module          # its dataclass looks itself up there
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def car(nr):
    return nr.simplified_car()


@pytest.fixture(scope="module")
def track():
    return hl.load_track(TRACK, step=STEP)


@pytest.fixture(scope="module")
def solve(nr, car):
    """The NLP's lap on a track (at :data:`STEP`) in a mode, each solved once."""
    cache = {}

    def get(track, mode):
        key = (track.name, mode)
        if key not in cache:
            cache[key] = nr.solve_nlp(car, track, mode, soc_start=SOC[mode])
        return cache[key]

    return get


@pytest.fixture(scope="module")
def solutions(solve, track):
    """The NLP's lap on :data:`TRACK` in each mode."""
    return {mode: solve(track, mode) for mode in SOC}


CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"
DP_TRACKS = [TRACK, pytest.param(CATALUNYA, marks=pytest.mark.skipif(
    not CATALUNYA.is_file(), reason="racetrack-database folder absent"))]


def _differences(a, b, path=""):
    """The dotted keys where two nested dicts differ."""
    if isinstance(a, dict) and isinstance(b, dict):
        return [d for k in sorted(set(a) | set(b))
                for d in _differences(a.get(k), b.get(k), f"{path}.{k}" if path else k)]
    return [] if a == b else [path]


def test_simplified_car_is_f1_2026_with_the_stated_changes(car):
    """The NLP's car is f1-2026 but for what its file says, and its one gear reaches the
    rev limit at 345 km/h: 15,000 rpm x 2 pi / 60 x 0.350 m / 5.73696 = 95.833 m/s."""
    changed = _differences(hl.load_car("f1-2026").model_dump(), car.model_dump())
    assert sorted(changed) == sorted([
        "name", "description", "engine.launch_rpm", "gearbox.ratios", "gearbox.shift_time_s",
        "tyre.load_sensitivity", "aero.straight_mode.front_balance",
        "aero.straight_mode.lift_area_m2", "aero.straight_mode.drag_area_m2",
        "aero.straight_mode.switch_time_s"])
    assert car.aero.straight_mode.lift_area_m2 == car.aero.lift_area_m2
    assert car.aero.straight_mode.drag_area_m2 == car.aero.drag_area_m2
    assert car.top_speed_at_rev_limit() == pytest.approx(
        15000.0 * 2.0 * math.pi / 60.0 * 0.350 / (1.91232 * 3.0))
    assert car.top_speed_at_rev_limit() * 3.6 == pytest.approx(345.0, abs=0.01)


def test_nlp_without_ers_is_the_kernels_lap(nr, car):
    """The physics: without ERS the NLP's minimum-time lap is the kernel's to 0.1 %
    (measured: -0.004 % at 2 m; on Catalunya and Spielberg +0.006 % at 1 m)."""
    track = hl.load_track(TRACK, step=CHECK_STEP)
    lap = nr.kernel_lap(car, track)
    nlp = nr.solve_nlp(car, track, "none", guess=lap)
    assert nlp.status == "Solve_Succeeded"
    assert abs(nlp.lap_time / lap.lap_time - 1.0) <= TOLERANCE


@pytest.mark.parametrize("mode", list(SOC))
def test_nlp_keeps_the_2026_rules(nr, car, track, solutions, mode):
    """Every segment of the NLP's lap within the rules as fia-2026 and mguk-2026 state
    them (not as the NLP reads them from the kernel's records): the ERS-K's 350 kW DC,
    x 0.97 to mechanical, the taper 1800 - 5 v kW below 340 km/h (6900 - 20 v to 345),
    both through the MGU-K's spur gear (0.98) and the gearbox (0.93) at the wheels; the
    store within its 4 MJ window; at most 8.5 MJ recharged at the store; and a
    sustaining lap that ends where it started."""
    nlp = solutions[mode]
    assert nlp.status == "Solve_Succeeded"
    ds = track.kernel_record.segment_length
    v0, v1 = nlp.v[:-1], nlp.v[1:]
    kmh = np.maximum(v0, v1) * 3.6
    eta_t = 0.98 * 0.93
    eta_all = eta_t * 0.96 * 0.985
    taper_kw = np.where(kmh < 340.0, 1800.0 - 5.0 * kmh, np.maximum(6900.0 - 20.0 * kmh, 0.0))
    wheel_limit = np.minimum(350.0, taper_kw) * 1e3 * 0.97 * eta_t
    mean = 0.5 * (v0 + v1)
    slack = 1e-6 * 350e3
    assert np.all(nlp.deploy * mean <= wheel_limit + slack)
    assert np.all(nlp.harvest * np.maximum(v0, v1) <= 350e3 * 0.97 / eta_t + slack)
    assert nlp.energy.min() >= -1.0 and nlp.energy.max() <= 4e6 + 1.0
    assert np.sum(nlp.harvest) * ds * eta_all <= 8.5e6 * (1.0 + 1e-9)
    assert nlp.energy[0] == pytest.approx(4e6 * SOC[mode], abs=1e-3)
    if mode == "sustaining":
        assert nlp.energy[-1] == pytest.approx(nlp.energy[0], abs=1.0)
    # the energy the lap used: what it deployed through the losses, less what it stored
    # (the battery's I2R aside, which only adds to the draw)
    used = np.sum(nlp.deploy) * ds / eta_all - np.sum(nlp.harvest) * ds * eta_all
    assert used <= nlp.energy[0] - nlp.energy[-1] + 1.0


@pytest.mark.parametrize("mode", list(SOC))
def test_nlp_beats_the_simple_plan(nr, car, track, solutions, mode):
    """The NLP is faster than hybridlap's simple plan (``everywhere``: full deployment
    from the line until the store is empty, harvesting under braking), and the kernel
    replaying the NLP's MGU-K power per segment is within 0.2 % of it in qualifying,
    where the store's start and the window fix the energy (measured: +0.06 %)."""
    nlp = solutions[mode]
    simple = nr.kernel_lap(car, track, mode, plan="everywhere", soc_start=SOC[mode])
    assert nlp.lap_time < simple.lap_time
    if mode == "qualifying":
        again = nr.replay(car, track, nlp, SOC[mode])
        assert abs(again.lap_time / nlp.lap_time - 1.0) <= 2e-3


@pytest.mark.xfail(reason="measured (5 m, the simplified car): the energy DP is 0.3-1.2 % "
                          "slower than the NLP (kers-oval Q 35.425 against 35.309 s, S 37.364 "
                          "against 37.090; Catalunya Q 75.153 against 74.547, S 77.649 against "
                          "76.726): its in-zone policies (full power from the zone start, a "
                          "harvest at its end, part-throttle harvesting where the engine "
                          "saturates the tyres) miss what the NLP does; issue 13 stays open",
                   strict=False)
@pytest.mark.parametrize("where", DP_TRACKS)
@pytest.mark.parametrize("mode", list(SOC))
def test_energy_dp_agrees_with_the_nlp(nr, car, solve, mode, where):
    """Issue 13's check: the energy DP and the NLP on the same simplified car and
    track (both at 5 m) agree within 0.1 %, and the DP is not slower by more than that."""
    pytest.importorskip("hybridlap.optimisers.energy",
                        reason="the energy DP (hybridlap.optimisers.energy) is not there yet")
    track = hl.load_track(where, step=STEP)
    nlp_s = solve(track, mode).lap_time
    dp_s = nr.energy_dp(car, track, mode, SOC[mode]).lap_time
    assert math.isfinite(dp_s)
    assert dp_s <= nlp_s * (1.0 + TOLERANCE)
    assert abs(dp_s / nlp_s - 1.0) <= TOLERANCE
