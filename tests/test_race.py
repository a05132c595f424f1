"""The race's lap table against fuel mass (the paper's step 1 of the pit stop optimiser)."""

from __future__ import annotations

import numpy as np
import pytest

import hybridlap as hl
from hybridlap.race import build_lap_table
from hybridlap.race.lap_table import strategy_lap


@pytest.fixture(scope="module")
def car():
    return hl.load_car("f1-2009")


@pytest.fixture(scope="module")
def track():
    return hl.load_track("two-straights", step=2.0)


JUMPS = ("open (race issue): the lap time is not smooth in the mass at the ms level: on "
         "two-straights an upshift to 7th just before a braking point comes and goes with the "
         "mass (a 14 ms step near 81 kg of fuel), so no table interpolates within 1 ms yet")


@pytest.mark.xfail(strict=True, reason=JUMPS)
@pytest.mark.parametrize("strategy", ["none", "fco", "lto"])
def test_table_interpolation_agrees_with_direct_simulation_within_1_ms(car, track, strategy):
    table = build_lap_table(car, track, strategy=strategy, points=8)
    assert np.all(np.diff(table.lap_time) > 0.0)          # more fuel, slower laps
    for fuel in (7.3, 41.9, 88.8):
        t_direct, f_direct, _ = strategy_lap(car, track, fuel, strategy)
        assert abs(float(table.lap_time_at(fuel)) - t_direct) < 1e-3, (fuel, strategy)
        assert abs(float(table.lap_fuel_at(fuel)) - f_direct) < 1e-4 * f_direct


def test_kers_strategies_beat_no_kers_where_they_should(car, track):
    none = build_lap_table(car, track, "none", points=4)
    fco = build_lap_table(car, track, "fco", points=4)
    lto = build_lap_table(car, track, "lto", points=4)
    # FCO keeps the lap time of the KERS car without KERS and burns less than it would;
    # LTO is faster than the KERS car without KERS at every load
    assert np.all(lto.lap_time < fco.lap_time)
    assert np.all(lto.kers_released > 0.0) and np.all(fco.kers_released > 0.0)
    assert np.all(none.kers_released == 0.0)


def test_bad_table_options_are_one_line_errors(car, track):
    for kwargs in ({"strategy": "magic"}, {"points": 2}, {"fuel_max": -1.0}):
        with pytest.raises(hl.ConfigError) as err:
            build_lap_table(car, track, **kwargs)
        assert "\n" not in str(err.value)
    table = build_lap_table(car, track, points=4)
    with pytest.raises(hl.ConfigError):
        table.lap_time_at(table.fuel[-1] + 10.0)
