"""No phantom shift (issue 14): the gear trace of a lap is one a driver could drive.

A phantom shift was an upshift at a braking point, shown for a few metres in
the gear channel (Monza: 6 -> 7 for 6 m at 2469 m and 2796 m), because the
braking gear was the highest gear above the downshift speed whatever gear the
car arrived in. Checked here on the 25 racing lines of the racetrack database,
with and without KERS and for the power-unit cars:

- no braking segment is in a higher gear than the segment before it (the car
  never shifts up while braking);
- every upshift is held at least the shift time (the torque cut lasts that
  long: a shorter run means the shift never finished);
- no upshift is followed by a braking point within the shift time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import hybridlap as hl
from hybridlap.models.powertrain import braking_road_speeds

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
BRIDGES = {"Suzuka": 1}
RACELINES = sorted(DATABASE.glob("racelines/*.csv")) if DATABASE.is_dir() else []
pytestmark = pytest.mark.skipif(not DATABASE.is_dir(), reason="racetrack-database folder absent")


def gear_faults(lap, shift_time: float) -> list[str]:
    """What is wrong with a lap's gear trace (empty: nothing)."""
    ch = lap.channels
    gear = ch["gear"].to_numpy()
    braking = ch["mode"].to_numpy() < 0
    node_time = lap.time                       # N + 1 node times [s]
    distance = ch["distance"].to_numpy()
    n = gear.size
    faults = []
    up_into_braking = np.flatnonzero(braking[1:] & (gear[1:] > gear[:-1])) + 1
    faults += [f"upshift {gear[i - 1]}->{gear[i]} while braking at {distance[i]:.0f} m"
               for i in up_into_braking]
    for i in np.flatnonzero(gear[1:] > gear[:-1]) + 1:
        j = i
        while j < n and gear[j] == gear[i]:
            j += 1
        if j < n and node_time[j] - node_time[i] < shift_time:
            faults.append(f"gear {gear[i]} held {node_time[j] - node_time[i]:.3f} s "
                          f"from {distance[i]:.0f} m")
        k = i
        while k < n and not braking[k]:
            k += 1
        if k < n and node_time[k] - node_time[i] < shift_time:
            faults.append(f"upshift at {distance[i]:.0f} m, braking {node_time[k] - node_time[i]:.3f}"
                          " s later")
    return faults


@pytest.fixture(scope="module")
def cars():
    return {name: hl.load_car(name) for name in ("f1-2009", "f1-2019", "f1-2026")}


@pytest.mark.parametrize("path", RACELINES, ids=[p.stem for p in RACELINES])
def test_no_phantom_shift(cars, path):
    track = hl.load_track(path, step=1.0, bridges=BRIDGES.get(path.stem, 0))
    runs = [("f1-2009", "none"), ("f1-2009", "E2")]
    if path.stem in ("Monza", "Catalunya", "Suzuka", "Spa", "Hockenheim"):
        runs += [("f1-2019", None), ("f1-2026", None)]
    for name, kers in runs:
        car = cars[name]
        lap = hl.simulate_lap(car, track, kers=kers)
        faults = gear_faults(lap, car.gearbox.shift_time_s)
        assert not faults, f"{name} {kers} {path.stem}: {faults[:5]}"


def test_monza_braking_points_hold_the_gear(cars):
    """The issue's case: at Monza's braking points at 2469 m and 2796 m the car
    brakes in the gear it arrived in or a lower one."""
    track = hl.load_track(DATABASE / "racelines" / "Monza.csv", step=1.0)
    lap = hl.simulate_lap(cars["f1-2009"], track, kers="none")
    ch = lap.channels
    for at in (2469.0, 2796.0):
        i = int(np.searchsorted(ch["distance"].to_numpy(), at))
        window = slice(i - 30, i + 30)
        gear = ch["gear"].to_numpy()[window]
        braking = ch["mode"].to_numpy()[window] < 0
        assert braking.any()
        first = int(np.flatnonzero(braking)[0])
        assert gear[first:].max() <= gear[first - 1]


def test_braking_bands_from_the_rpm_limits():
    """Gear g's braking band starts at the higher of its downshift speed and the
    rev limit in the gear below (hand computation for two gears)."""
    ratios = np.array([10.0, 8.0, 5.0])
    band = braking_road_speeds(ratios, 0.3, rev_limit=1800.0, downshift_speed=1500.0)
    assert band[0] == 0.0
    assert band[1] == pytest.approx(max(1500.0 * 0.3 / 8.0, 1800.0 * 0.3 / 10.0))
    # wide step: the downshift speed binds
    assert band[2] == pytest.approx(max(1500.0 * 0.3 / 5.0, 1800.0 * 0.3 / 8.0))
    assert band[2] == pytest.approx(1500.0 * 0.3 / 5.0)
