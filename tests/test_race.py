"""The race: lap tables against fuel, the pit-stop lap, the race lap by lap and the
pit stop optimiser (SAE 2008-01-2964, Figs. 17-22), checked against direct
simulation, closed forms and enumeration."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import hybridlap as hl
from hybridlap.cli import main
from hybridlap.optimisers.pso import RaceProblem
from hybridlap.race import (RaceModel, Strategy, build_lap_table, pit_geometry, pit_in_loss,
                            pit_out_loss, race_laps, race_settings)
from hybridlap.race.lap_table import strategy_lap
from hybridlap.race.pit import _lane_times
from hybridlap.solver.lap import packed, run_kernel

from helpers import DATABASE, Reference

CATALUNYA = DATABASE / "racelines" / "Catalunya.csv"
needs_catalunya = pytest.mark.skipif(not CATALUNYA.is_file(), reason="needs ../shared")


@pytest.fixture(scope="module")
def car():
    return hl.load_car("f1-2009")


@pytest.fixture(scope="module")
def track():
    return hl.load_track("two-straights", step=2.0)


@pytest.fixture(scope="module")
def short_race(car, track):
    """A 12-lap race on two-straights (about 1.05 kg a lap) with a 9 kg tank: it needs
    at least one stop."""
    return RaceProblem(car, track, "none", settings={"laps": 12, "tank_kg": 9.0})


# --------------------------------------------------------------------------- lap tables

@pytest.mark.parametrize("strategy", ["none", "fco", "lto"])
def test_table_interpolation_agrees_with_direct_simulation_within_1_ms(car, track, strategy):
    table = build_lap_table(car, track, strategy=strategy)
    # more fuel, slower laps (the LTO's re-optimised plan, and the segment where its
    # periodic lap runs the store empty, may make up a ms: 1.006 ms once at 4.8 kg)
    assert np.all(np.diff(table.lap_time) > (0.0 if strategy == "none" else -1.5e-3))
    for fuel in (7.3, 41.9, 63.35, 88.8, 104.1):
        assert not any(a <= fuel <= b for a, b in table.steps)
        t_direct, f_direct, k_direct = strategy_lap(car, track, fuel, strategy)
        assert abs(table.lap_time_at(fuel) - t_direct) < 1e-3, (fuel, strategy)
        assert abs(table.lap_fuel_at(fuel) - f_direct) < 5e-4 * f_direct
        if strategy == "none":
            assert table.at("kers_released", fuel) == 0.0
        else:
            assert abs(table.at("kers_released", fuel) - k_direct) < 0.02 * k_direct


@needs_catalunya
def test_catalunya_table_within_1_ms_at_random_loads(car):
    track = hl.load_track(CATALUNYA)
    table = build_lap_table(car, track)
    rng = np.random.default_rng(2009)
    fuels = [f for f in rng.uniform(0.0, 110.0, 40)
             if not any(a - 1e-6 <= f <= b + 1e-6 for a, b in table.steps)]
    assert len(fuels) >= 38
    worst = max(abs(table.lap_time_at(f) - strategy_lap(car, track, f)[0]) for f in fuels)
    assert worst < 1e-3, worst
    # the located steps are narrow
    assert all(b - a < 0.01 for a, b in table.steps)


@needs_catalunya
@pytest.mark.parametrize("strategy", ["fco", "lto"])
def test_catalunya_kers_tables_within_1_ms(car, strategy):
    track = hl.load_track(CATALUNYA)
    table = build_lap_table(car, track, strategy)
    rng = np.random.default_rng(66)
    for fuel in rng.uniform(0.0, 110.0, 6):
        if any(a - 1e-6 <= fuel <= b + 1e-6 for a, b in table.steps):
            continue
        t, f, _ = strategy_lap(car, track, fuel, strategy)
        assert abs(table.lap_time_at(fuel) - t) < 1e-3, (strategy, fuel)
        # the LTO optimises time; with the V8 flow map (enrichment at full load) its fuel
        # moves by up to ~0.07 % from one load to the next as the optimum's zone energies
        # change step by step, which no table between loads can follow
        assert abs(table.lap_fuel_at(fuel) - f) < (1e-3 if strategy == "lto" else 5e-4) * f


def test_kers_strategies_beat_no_kers_where_they_should(car, track):
    none = build_lap_table(car, track, "none", fuel_max=40.0)
    fco = build_lap_table(car, track, "fco", fuel_max=40.0)
    lto = build_lap_table(car, track, "lto", fuel_max=40.0)
    for fuel in (5.0, 20.0, 35.0):
        # LTO is faster than the KERS car without KERS (the FCO's lap); the FCO burns less
        # than that lap would, and both release energy; none releases none
        car_k_lap = strategy_lap(car, track, fuel, "fco")
        assert lto.lap_time_at(fuel) < fco.lap_time_at(fuel) - 0.05
        assert abs(fco.lap_time_at(fuel) - car_k_lap[0]) < 1e-3
        assert fco.at("kers_released", fuel) > 0 and lto.at("kers_released", fuel) > 0
        assert none.at("kers_released", fuel) == 0.0


def test_bad_table_options_are_one_line_errors(car, track):
    for kwargs in ({"strategy": "magic"}, {"points": 1}, {"fuel_max": -1.0}):
        with pytest.raises(hl.ConfigError) as err:
            build_lap_table(car, track, **kwargs)
        assert "\n" not in str(err.value)
    table = build_lap_table(car, track, fuel_max=20.0)
    with pytest.raises(hl.ConfigError):
        table.lap_time_at(25.0)


# --------------------------------------------------------------------------- pit lap

def test_pit_lane_arrival_matches_solve_ivp_braking(car, track):
    """Into the box: the limit until the braking point, then braking to rest at the
    friction limit, by solve_ivp (helpers.Reference) on a straight."""
    g = pit_geometry(track, race_settings({}))
    mass = car.total_mass
    t_in, _ = _lane_times(car, g, mass, mass)
    ref = Reference(car)
    assert ref.m == mass
    d_brake, t_brake = ref.braking_run(g.speed_limit, 0.005)   # (0.3 ms short of rest)
    expected = (g.lane_before_box - d_brake) / g.speed_limit + t_brake
    assert abs(t_in - expected) < 1e-3, (t_in, expected)


def test_pit_losses_are_sensible_and_the_approximation_is_close(car, track):
    g = pit_geometry(track, race_settings({}))
    m = car.mass.car_with_driver_kg + 30.0
    exact = pit_in_loss(car, track, g, m), pit_out_loss(car, track, g, m)
    approx = (pit_in_loss(car, track, g, m, "approximate"),
              pit_out_loss(car, track, g, m, "approximate"))
    # the lane is slower than the racing line it bypasses: each side costs seconds
    lane = g.lane_before_box + g.lane_after_box
    assert all(2.0 < x < lane / g.speed_limit for x in exact)
    assert all(abs(a - e) < 2.0 for a, e in zip(approx, exact))
    with pytest.raises(hl.ConfigError):
        pit_in_loss(car, track, g, m, "guess")


def test_stationary_time_is_refuel_or_tyres_plus_allowance():
    s = race_settings({"refuel_rate_l_s": 10.0, "fuel_density_kg_l": 0.75,
                       "tyre_change_s": 4.0, "stop_allowance_s": 1.5})
    assert s.stationary_time(7.5) == pytest.approx(4.0 + 1.5)          # 1 s of fuel
    assert s.stationary_time(60.0) == pytest.approx(8.0 + 1.5)         # 8 s of fuel


# --------------------------------------------------------------------------- the race

def test_race_length_is_the_least_whole_laps_over_305_km(track):
    s = race_settings({})
    n = race_laps(track, s)
    assert (n - 1) * track.length <= 305e3 < n * track.length
    assert race_laps(track, race_settings({"laps": 25})) == 25


def test_race_time_is_the_sum_of_laps_and_pit_losses(car, track, short_race):
    """Recomputed independently: every lap simulated directly at its fuel, the
    standing start, the pit sides and the stationary time by their own calls."""
    m = short_race.model
    strategy = m.minimal_strategy((6,))
    laps = m.simulate(strategy)
    dry = car.mass.car_with_driver_kg
    g = m.geometry
    total = 0.0
    fuel = strategy.fuel_loads_kg[0]
    for i, row in laps.iterrows():
        # the fuel carried over from the direct laps agrees with the table's to 1 g
        assert abs(row["fuel_start_kg"] - fuel) < 1e-3
        fuel = row["fuel_start_kg"]
        arrays = packed(car, dry + fuel)
        flying = run_kernel(arrays, track)
        lap_t, burn = flying.lap_time, flying.fuel_used
        if row["lap"] == 1:
            standing = run_kernel(arrays, track, standing_start=True)
            lap_t, burn = standing.lap_time, standing.fuel_used
        end = fuel - burn
        if row["pit"]:
            added = strategy.fuel_loads_kg[1]
            lap_t += pit_in_loss(car, track, g, dry + fuel)
            st = m.settings
            lap_t += max(added / (st.fuel_density_kg_l * st.refuel_rate_l_s),
                         st.tyre_change_s) + st.stop_allowance_s
            after = end + added
            lap_t += pit_out_loss(car, track, g, dry + after)   # booked on the in-lap here
            fuel = after
        else:
            fuel = end
        total += lap_t
        assert abs(row["fuel_used_kg"] - burn) < 5e-4 * burn
    race = float(laps["lap_time_s"].sum())
    assert abs(race - total) < 1e-3 * len(laps), (race, total)
    assert laps["fuel_end_kg"].iloc[-1] == pytest.approx(m.min_fuel, abs=1e-6)
    assert laps["pit"].sum() == 1 and laps.loc[laps["pit"], "lap"].item() == 6


def test_more_start_fuel_never_shortens_the_first_stint(short_race):
    m = short_race.model
    base = m.minimal_strategy((6,))
    first = m.simulate(base)
    for extra in (0.25, 0.5, 1.0):
        more = Strategy(base.stop_laps, (base.fuel_loads_kg[0] + extra,) + base.fuel_loads_kg[1:])
        laps = m.simulate(more)
        stint = laps["stint"] == 1
        assert np.all(laps.loc[stint, "lap_time_s"].to_numpy()
                      >= first.loc[stint, "lap_time_s"].to_numpy() - 1e-12)
    assert np.all(np.diff(m.tables.flying.lap_time) > 0.0)


def test_a_strategy_that_runs_dry_is_infeasible_with_a_clear_message(short_race):
    m = short_race.model
    good = m.minimal_strategy((6,))
    dry = Strategy(good.stop_laps, (good.fuel_loads_kg[0] - 1.5, good.fuel_loads_kg[1]))
    with pytest.raises(hl.InfeasibleError, match=r"runs dry on lap [0-9]+") as err:
        m.simulate(dry)
    assert "\n" not in str(err.value)
    over = Strategy(good.stop_laps, (good.fuel_loads_kg[0], 8.5))
    with pytest.raises(hl.InfeasibleError, match="overfills"):
        m.simulate(over)
    # no stop at all cannot fit in the tank: the optimisers report it, never pick it
    result = short_race.solve("exact", stops=(0, 1, 2))
    zero = result.by_stops.set_index("stops").loc[0]
    assert not zero["feasible"] and "tank" in zero["reason"]
    assert result.best.stops >= 1


def test_exact_optimiser_equals_the_brute_force(short_race):
    bf = short_race.solve("brute-force", stops=(1, 2, 3))
    ex = short_race.solve("exact", stops=(1, 2, 3))
    b, e = bf.by_stops.set_index("stops"), ex.by_stops.set_index("stops")
    for k in (1, 2, 3):
        assert b.loc[k, "race_time_s"] == pytest.approx(e.loc[k, "race_time_s"], abs=1e-9)
        assert tuple(b.loc[k, "stop_laps"]) == tuple(e.loc[k, "stop_laps"])
        # the DP's own sum agrees with racing its strategy lap by lap
        assert e.loc[k, "dp_race_time_s"] == pytest.approx(e.loc[k, "race_time_s"], abs=1e-9)
    assert bf.race_time == pytest.approx(ex.race_time, abs=1e-9)
    assert len(bf.strategies) == math.comb(11, 1) + math.comb(11, 2) + math.comb(11, 3)


@needs_catalunya
def test_exact_equals_brute_force_on_a_66_lap_catalunya_race(car):
    p = RaceProblem(car, hl.load_track(CATALUNYA), "none", settings={"laps": 66})
    bf = p.solve("brute-force")
    ex = p.solve("exact", stops=(1, 2))
    assert len(bf.strategies) == 65 + math.comb(65, 2)
    b, e = bf.by_stops.set_index("stops"), ex.by_stops.set_index("stops")
    for k in (1, 2):
        assert b.loc[k, "race_time_s"] == pytest.approx(e.loc[k, "race_time_s"], abs=1e-9)
        assert tuple(b.loc[k, "stop_laps"]) == tuple(e.loc[k, "stop_laps"])
    # a 66-lap race needs about 140 kg of fuel: more than the 110 kg tank
    with pytest.raises(hl.InfeasibleError, match="needs at least 1 stop;"):
        p.solve("exact", stops=(0,))


def test_carrying_fuel_pays_only_where_refuelling_is_slow(car, track):
    """With the fuel each stint ends with as a choice (a reserve grid), the exact
    optimiser can only improve on the just-enough strategies, its strategies race
    to its own value, and with a slow rig (1 l/s) carrying fuel from the start
    beats refuelling it."""
    fast = RaceProblem(car, track, "none", settings={"laps": 12, "tank_kg": 9.0})
    slow = RaceProblem(car, track, "none", settings={"laps": 12, "tank_kg": 9.0,
                                                       "refuel_rate_l_s": 1.0})
    for p in (fast, slow):
        plain = p.solve("exact", stops=(1, 2)).by_stops.set_index("stops")
        grid = p.solve("exact", stops=(1, 2), reserve_step=0.25,
                       reserve_max=4.0).by_stops.set_index("stops")
        for k in (1, 2):
            assert grid.loc[k, "race_time_s"] <= plain.loc[k, "race_time_s"] + 1e-9
            assert grid.loc[k, "dp_race_time_s"] == pytest.approx(grid.loc[k, "race_time_s"],
                                                                  abs=1e-9)
        if p is slow:
            assert grid.loc[1, "race_time_s"] < plain.loc[1, "race_time_s"] - 0.1
            carried = grid.loc[1, "fuel_loads_kg"]
            assert carried[0] > plain.loc[1, "fuel_loads_kg"][0] + 0.2   # more at the start
    with pytest.raises(hl.ConfigError):
        fast.solve("exact", reserve_step=-1.0)


def test_exact_optimiser_with_tyres_equals_the_brute_force(car, track):
    settings = {"laps": 12, "tank_kg": 20.0, "two_compounds": True, "compounds": [
        {"name": "soft", "offset_s": 0.0, "degradation_s_per_lap": 0.25, "max_laps": 8},
        {"name": "hard", "offset_s": 0.6, "degradation_s_per_lap": 0.05}]}
    p = RaceProblem(car, track, "none", settings=settings)
    bf = p.solve("brute-force", stops=(1, 2))
    ex = p.solve("exact", stops=(1, 2))
    assert bf.race_time == pytest.approx(ex.race_time, abs=1e-9)
    assert bf.best.compounds == ex.best.compounds and len(set(ex.best.compounds)) == 2
    # tyre losses are in the laps: each lap's loss is its compound's at its age
    laps = ex.laps
    soft = laps["compound"] == "soft"
    assert np.allclose(laps.loc[soft, "tyre_loss_s"], 0.25 * laps.loc[soft, "tyre_age"])


def test_bad_race_configurations_are_one_line_errors(car, track):
    for values in ({"laps": -3}, {"laps": 0}, {"tank_kg": 0.5, "min_fuel_kg": 1.0},
                   {"pit_speed_kmh": 0.0}, {"refuel_rate_l_s": -1}, {"pit_model": "guess"},
                   {"tyres": "soft"}):
        with pytest.raises(hl.ConfigError) as err:
            race_settings(values)
        assert "\n" not in str(err.value)
    with pytest.raises(hl.ConfigError):
        RaceModel(car, track, "magic")
    p = RaceProblem(car, track, "none", settings={"laps": 5})
    with pytest.raises(hl.ConfigError):
        p.solve("guess")
    with pytest.raises(hl.ConfigError):
        p.solve("exact", stops=(7,))
    with pytest.raises(hl.ConfigError):
        p.model.minimal_strategy((4, 2))


# --------------------------------------------------------------------------- CLI

def test_race_command_writes_tables_plots_and_json(tmp_path, capsys):
    out = tmp_path / "race"
    code = main(["race", "--track", "two-straights", "--step", "2", "--laps", "12",
                 "--tank", "9", "--method", "brute-force", "--out", str(out), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("race_time_s", "race_fuel_kg", "stops", "stop_laps", "fuel_loads_kg",
                "runtime_s"):
        assert key in summary
    assert summary["stops"] == len(summary["stop_laps"]) == len(summary["fuel_loads_kg"]) - 1
    for name in ("race_laps.csv", "strategies.csv", "best_by_stops.csv", "lap_table.csv",
                 "summary.json", "race_laps.png", "fig18_one_stop.png", "fig19_two_stop.png",
                 "fig20_race_fuel.png"):
        assert (out / name).is_file(), name
    import pandas as pd

    laps = pd.read_csv(out / "race_laps.csv")
    assert len(laps) == 12 and laps["lap_time_s"].sum() == pytest.approx(
        summary["race_time_s"], abs=2e-3)


def test_race_settings_file_with_tyres(tmp_path, capsys):
    settings = tmp_path / "race.toml"
    settings.write_text('laps = 10\ntank_kg = 8.0\ntwo_compounds = true\n'
                        '[[compounds]]\nname = "soft"\ndegradation_s_per_lap = 0.3\n'
                        '[[compounds]]\nname = "hard"\noffset_s = 0.5\n', encoding="utf-8")
    out = tmp_path / "race"
    code = main(["race", "--track", "two-straights", "--step", "2", "--settings",
                 str(settings), "--out", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["laps"] == 10 and set(summary["compounds"]) == {"soft", "hard"}
    settings.write_text('laps = 10\npit_sped_kmh = 80\n', encoding="utf-8")
    code = main(["race", "--track", "two-straights", "--settings", str(settings),
                 "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "pit_sped_kmh" in err
    assert str(settings) in err


@pytest.mark.parametrize("argv, field", [
    (["--laps", "-3"], "laps"), (["--tank", "0.5"], "tank_kg"),
    (["--pit-speed", "0"], "pit_speed_kmh"), (["--strategy", "magic"], "strategy"),
    (["--method", "guess"], "method"), (["--stops", "9"], "stops")])
def test_race_command_bad_options_exit_2_with_one_line(tmp_path, capsys, argv, field):
    out = tmp_path / "race"
    code = main(["race", "--track", "two-straights", "--out", str(out)] + argv)
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and field in err, err
    assert not out.exists()
