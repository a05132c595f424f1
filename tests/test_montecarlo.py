"""Monte Carlo races (after Heilmeier et al. 2020), checked against the deterministic race,
a second implementation written here in plain Python, the distributions they draw from,
and their own promises: common random numbers and results reproducible from the seed.
Serial runs only; the cluster runs are in test_cluster.py."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy import stats

import hybridlap as hl
from hybridlap.cli import main
from hybridlap.exceptions import ConfigError
from hybridlap.optimisers.pso import RaceProblem
from hybridlap.race.montecarlo import (DRAW_BLOCK, Draws, MonteCarloProblem, _run_blocks,
                                       parse_strategy, race_draws)
from hybridlap.race.montecarlo_settings import SC_LENGTHS, VSC_LENGTHS, MonteCarloSettings
from hybridlap.race.settings import race_settings

QUIET = dict(sc_probability_start_lap=0.0, sc_probability_racing_lap=0.0,
             vsc_probability_start_lap=0.0, vsc_probability_racing_lap=0.0,
             lap_time_sigma_s=0.0, pit_stop_fisk=())
"""No random event at all."""


@pytest.fixture(scope="module")
def race():
    """A 30-lap race on two-straights with a 20 kg tank: 1 to 4 stops are feasible."""
    car = hl.load_car("f1-2009")
    track = hl.load_track("two-straights", step=2.0)
    problem = RaceProblem(car, track, "none", settings={"laps": 30, "tank_kg": 20.0})
    return problem, problem.solve("exact")


@pytest.fixture(scope="module")
def strategies(race):
    problem, best = race
    out = [problem.model.minimal_strategy(tuple(r.stop_laps)) for r in best.by_stops.itertuples()
           if r.feasible]
    assert len(out) >= 3
    return out


def reference_races(problem: MonteCarloProblem, d: Draws):
    """The Monte Carlo race rules of hybridlap.race.montecarlo_kernel, again, in plain
    Python on the lap tables' own interpolation (LapTable.at) and RaceModel.stationary."""
    m, s = problem.model, problem.settings
    t = m.tables
    t_ref = t.flying.at("lap_time", m.min_fuel)
    floor = {1: s.sc_lap_factor * t_ref, 2: s.vsc_lap_factor * t_ref}
    fuel_f = {0: 1.0, 1: s.sc_fuel_factor, 2: s.vsc_fuel_factor}
    pit_f = {0: 1.0, 1: s.sc_pit_loss_factor, 2: s.vsc_pit_loss_factor}
    n = m.laps
    rows = []
    for i in range(d.phase.shape[0]):
        ph = [int(x) for x in d.phase[i]]
        if d.fail_lap[i]:
            rows.append([math.inf] * len(problem.strategies))
            continue
        cars = []
        for k, strat in enumerate(problem.strategies):
            cars.append({"fuel": strat.fuel_loads_kg[0], "time": 0.0, "stops": list(
                strat.stop_laps), "made": 0, "age": 0, "pending": 0.0, "last": None,
                "k": k})
        phase_id = 0
        for lap in range(1, n + 1):
            p = ph[lap - 1]
            if p and (lap == 1 or ph[lap - 2] != p):
                phase_id += 1
            for c in cars:
                k, strat = c["k"], problem.strategies[c["k"]]
                f = min(max(c["fuel"], 0.0), m.tank)
                comp = m.compounds[strat.compounds[c["made"]]] if strat.compounds else None
                tyre = comp.loss(c["age"]) if comp else 0.0
                green = t.flying.at("lap_time", f) + tyre
                burn = t.flying.at("lap_fuel", f)
                if lap == 1:
                    green += t.standing.at("extra_time", f)
                    burn += t.standing.at("extra_fuel", f)
                lap_time = green + d.noise[i, lap - 1] if p == 0 else max(green, floor[p])
                lap_time += c["pending"] * pit_f[p]
                end = c["fuel"] - burn * fuel_f[p]
                nxt = c["stops"][0] if c["stops"] else None
                planned = nxt == lap
                early = False
                if (not planned and nxt is not None and s.react_within_laps > 0
                        and (p == 1 or (s.react_to_vsc and p == 2)) and c["age"] >= 1
                        and c["last"] != phase_id and 0 < nxt - lap <= s.react_within_laps):
                    bound = c["stops"][1] if len(c["stops"]) > 1 else n
                    fill = problem.arrays["need"][k, c["made"] + 1, bound - lap]
                    early = fill <= m.tank + 1e-9
                if planned or early:
                    target = (problem.arrays["start_fuel"][k, c["made"] + 1] if planned
                              else fill)
                    added = max(target - end, 0.0)
                    lap_time += t.pit_in.at("loss", f) * pit_f[p]
                    lap_time += max(m.stationary(added) + d.pit_noise[i, c["made"]], 0.0)
                    c["fuel"] = end + added
                    c["pending"] = t.pit_out.at("loss", min(c["fuel"], m.tank))
                    c["stops"].pop(0)
                    c["made"] += 1
                    c["age"] = 0
                    if early:
                        c["last"] = phase_id
                else:
                    c["fuel"] = end
                    c["pending"] = 0.0
                    c["age"] += 1
                c["time"] += lap_time
            if s.sc_bunching and p == 1 and (lap == n or ph[lap] != 1):
                order = sorted(cars, key=lambda c: c["time"])
                for place, c in enumerate(order):
                    c["time"] = min(c["time"], order[0]["time"] + place * s.sc_gap_s)
        rows.append([c["time"] for c in cars])
    return np.array(rows)


def settings(**changes) -> MonteCarloSettings:
    return MonteCarloSettings(**changes)


# --------------------------------------------------------------------------- against truth

def test_without_random_events_every_draw_is_the_deterministic_race(race, strategies):
    problem, _ = race
    mc = MonteCarloProblem(problem.model, strategies, settings=settings(**QUIET))
    result = mc.run(700, seed=5, scheduler="serial")
    direct = np.array([problem.model.simulate(s)["lap_time_s"].sum() for s in strategies])
    assert np.allclose(result.race_times, direct[None, :], rtol=1e-12, atol=0.0)
    assert result.win_probability[np.argmin(direct)] == 1.0
    assert np.allclose(result.expected_loss, direct - direct.min(), rtol=1e-9, atol=1e-9)
    assert np.all(result.stops == np.array([s.stops for s in strategies])[None, :])


@pytest.mark.parametrize("react", [0, 3])
def test_every_rule_agrees_with_a_second_implementation(race, strategies, react):
    """Safety cars, VSCs, noise, pit-stop draws, bunching and (react=3) the reaction,
    on 300 draws with frequent phases."""
    problem, _ = race
    busy = settings(sc_probability_start_lap=0.5, sc_probability_racing_lap=0.08,
                    vsc_probability_start_lap=0.1, vsc_probability_racing_lap=0.08,
                    react_within_laps=react, sc_bunching=True)
    mc = MonteCarloProblem(problem.model, strategies, settings=busy)
    d = race_draws(busy, problem.model.laps, seed=11, block=0)
    d = Draws(d.phase[:300], d.noise[:300], d.pit_noise[:300], d.fail_lap[:300])
    assert (d.phase == 1).any() and (d.phase == 2).any()
    times, stops, moved = mc.race(d)
    expected = reference_races(mc, d)
    assert np.allclose(times, expected, rtol=1e-11, atol=1e-9)
    if react:
        assert moved.sum() > 0, "no stop was moved under a safety car"
        assert np.all(stops == np.array([s.stops for s in strategies])[None, :])
    else:
        assert moved.sum() == 0


def _one_safety_car(problem, first: int, laps: int, n_strategies: int = 1) -> Draws:
    n = problem.model.laps
    phase = np.zeros((1, n), dtype=np.int8)
    phase[0, first - 1:first - 1 + laps] = 1
    return Draws(phase, np.zeros((1, n)), np.zeros((1, n)), np.zeros(1, dtype=np.int64))


def test_a_stop_within_k_laps_moves_under_the_safety_car_and_saves_time(race):
    problem, _ = race
    model = problem.model
    plan = model.minimal_strategy((15,))
    quiet = settings(**QUIET)
    d = _one_safety_car(problem, 12, 2)          # laps 12 and 13 under the SC
    t0, _, moved0 = MonteCarloProblem(model, [plan], settings=quiet).race(d)
    assert moved0[0, 0] == 0
    t3, stops3, moved3 = MonteCarloProblem(model, [plan], settings=quiet,
                                           react_within_laps=3).race(d)
    assert moved3[0, 0] == 1 and stops3[0, 0] == 1
    # the stop moved to lap 12 (the first SC lap with the stop at most 3 laps away)
    assert t3[0, 0] == pytest.approx(reference_races(
        MonteCarloProblem(model, [plan], settings=quiet, react_within_laps=3), d)[0, 0],
        abs=1e-9)
    assert t3[0, 0] < t0[0, 0] - 5.0, "pitting under the SC should save most of a pit loss"
    # one lap of window: 15 - 13 = 2 laps away on the last SC lap, too far
    t1, _, moved1 = MonteCarloProblem(model, [plan], settings=quiet,
                                      react_within_laps=1).race(d)
    assert moved1[0, 0] == 0 and t1[0, 0] == t0[0, 0]


def test_a_safety_car_lap_is_the_factor_of_the_reference_lap(race):
    problem, _ = race
    model = problem.model
    plan = model.minimal_strategy((15,))
    quiet = settings(**QUIET, sc_fuel_factor=1.0)
    mc = MonteCarloProblem(model, [plan], settings=quiet)
    green, _, _ = mc.race(_one_safety_car(problem, 5, 1))
    base = mc.green_race_times[0]
    lap5 = float(mc.green[0][4, 1])
    assert green[0, 0] - base == pytest.approx(1.6 * mc.reference_lap() - lap5, abs=1e-9)


def test_bunching_closes_the_strategies_up_behind_the_safety_car(race, strategies):
    problem, _ = race
    d = _one_safety_car(problem, 25, 3)
    loose = MonteCarloProblem(problem.model, strategies, settings=settings(**QUIET))
    tight = MonteCarloProblem(problem.model, strategies, settings=settings(**QUIET,
                                                                          sc_bunching=True))
    t_loose, _, _ = loose.race(d)
    t_tight, _, _ = tight.race(d)
    assert np.ptp(t_tight) < np.ptp(t_loose)
    assert np.argmin(t_tight[0]) == np.argmin(t_loose[0])
    assert t_tight.min() == pytest.approx(t_loose.min(), abs=1e-9)


def test_a_failure_ends_every_strategy_and_the_summary_stays_valid_json(race, strategies):
    problem, _ = race
    mc = MonteCarloProblem(problem.model, strategies, settings=settings(failure_probability=1.0))
    result = mc.run(50, seed=1, scheduler="serial")
    assert np.all(np.isinf(result.race_times)) and not result.finished.any()
    assert np.all((result.fail_lap >= 1) & (result.fail_lap <= problem.model.laps))
    json.dumps(result.summary(), allow_nan=False)


# --------------------------------------------------------------------------- the draws

def test_safety_car_starts_and_lengths_follow_their_distributions():
    s = settings()
    n_laps, blocks = 60, 40
    draws = [race_draws(s, n_laps, 123, b) for b in range(blocks)]
    phase = np.concatenate([d.phase for d in draws])
    n = phase.shape[0]
    starts_first = phase[:, 0] == 1
    p = s.sc_probability_start_lap
    assert abs(starts_first.mean() - p) < 5 * math.sqrt(p * (1 - p) / n)
    # lengths of the SCs that start on lap 1 (none is cut by the flag at 60 laps)
    lengths = np.argmin(phase == 1, axis=1)[starts_first]
    mean = sum((i + 1) * q for i, q in enumerate(SC_LENGTHS))
    sd = math.sqrt(sum((i + 1 - mean) ** 2 * q for i, q in enumerate(SC_LENGTHS)))
    assert abs(lengths.mean() - mean) < 5 * sd / math.sqrt(lengths.size)
    assert set(np.unique(lengths)) <= {i + 1 for i, q in enumerate(SC_LENGTHS) if q > 0}
    # racing-lap starts: starts on laps 2..59 among draws with no phase running before them
    previous = phase[:, :-2]
    current = phase[:, 1:-1]
    free = previous == 0
    sc_starts = (current == 1) & free
    rate = sc_starts.sum() / free.sum()
    q = s.sc_probability_racing_lap
    assert abs(rate - q) < 5 * math.sqrt(q / free.sum())
    vsc_starts = (current == 2) & free & ~sc_starts
    q = s.vsc_probability_racing_lap * (1 - s.sc_probability_racing_lap)
    assert abs(vsc_starts.sum() / free.sum() - q) < 5 * math.sqrt(q / free.sum())
    assert not np.any((phase[:, -1] != 0) & (phase[:, -2] == 0)), "a phase started on the last lap"
    vsc_only = phase == 2
    assert vsc_only.any() and max(VSC_LENGTHS) > 0


def test_lap_noise_and_pit_stop_draws_have_the_stated_distributions():
    s = settings()
    d = race_draws(s, 66, 7, 0)
    z = d.noise.ravel()
    assert abs(z.mean()) < 5 * s.lap_time_sigma_s / math.sqrt(z.size)
    assert z.std() == pytest.approx(s.lap_time_sigma_s, rel=0.02)
    c, loc, scale = s.pit_stop_fisk
    pit = d.pit_noise.ravel() + s.pit_noise_mean
    for q in (0.1, 0.5, 0.9):
        assert np.quantile(pit, q) == pytest.approx(stats.fisk.ppf(q, c, loc, scale),
                                                    abs=0.03)
    assert s.pit_noise_mean == pytest.approx(stats.fisk.mean(c, loc, scale), rel=1e-12)


def test_the_same_seed_gives_the_same_draws_and_a_longer_run_starts_with_a_shorter_one(
        race, strategies):
    problem, _ = race
    mc = MonteCarloProblem(problem.model, strategies)
    a = mc.run(1200, seed=42, scheduler="serial")
    b = mc.run(1200, seed=42, scheduler="serial")
    c = mc.run(2 * DRAW_BLOCK + 1300, seed=42, scheduler="serial")
    other = mc.run(1200, seed=43, scheduler="serial")
    assert np.array_equal(a.race_times, b.race_times)
    assert np.array_equal(a.race_times, c.race_times[:1200])
    assert not np.array_equal(a.race_times, other.race_times)
    # the blocks raced in any grouping give the same draws
    shared = mc._shared(42, 1200)
    one = _run_blocks(shared, range(0, 3))
    split = _run_blocks(shared, range(0, 1)) + _run_blocks(shared, range(1, 3))
    for x, y in zip(one, split):
        assert all(np.array_equal(u, v) for u, v in zip(x[1:], y[1:]))


def test_common_random_numbers_adding_a_strategy_changes_nobody_elses_race(race, strategies):
    problem, _ = race
    two = MonteCarloProblem(problem.model, strategies[:2]).run(800, seed=9, scheduler="serial")
    more = MonteCarloProblem(problem.model, strategies).run(800, seed=9, scheduler="serial")
    assert np.array_equal(two.race_times, more.race_times[:, :2])
    assert np.array_equal(two.sc_laps, more.sc_laps)


# --------------------------------------------------------------------------- settings, CLI

def test_settings_are_validated_with_one_line_errors():
    with pytest.raises(ConfigError, match=r"monte_carlo.sc_length_probabilities: .*sum to 1"):
        race_settings({"monte_carlo": {"sc_length_probabilities": [0.5, 0.4]}})
    with pytest.raises(ConfigError, match=r"monte_carlo.sc_lap_factor: 0.5"):
        race_settings({"monte_carlo": {"sc_lap_factor": 0.5}})
    with pytest.raises(ConfigError, match=r"monte_carlo.pit_stop_fisk"):
        race_settings({"monte_carlo": {"pit_stop_fisk": [0.5, 0.0, 1.0]}})
    with pytest.raises(ConfigError, match="unknown key"):
        race_settings({"monte_carlo": {"safety_cars": 2}})


def test_a_given_strategy_is_parsed_and_checked(race):
    problem, _ = race
    s = parse_strategy(problem.model, "10,20")
    assert s.stop_laps == (10, 20)
    with pytest.raises(ConfigError, match="option --mc-strategy: 20,10"):
        parse_strategy(problem.model, "20,10")
    with pytest.raises(hl.InfeasibleError, match="option --mc-strategy: none"):
        parse_strategy(problem.model, "none")       # 30 laps do not fit in 20 kg


def test_race_monte_carlo_on_the_command_line(tmp_path, capsys):
    out = tmp_path / "mc"
    args = ["race", "--track", "two-straights", "--step", "5", "--kers", "E2", "--laps", "14",
            "--tank", "20", "--monte-carlo", "600", "--seed", "4", "--serial",
            "--mc-strategy", "7", "--react-sc", "2", "--out", str(out), "--json"]
    assert main(args) == 0
    summary = json.loads(capsys.readouterr().out)
    mc = summary["monte_carlo"]
    assert mc["samples"] == 600 and mc["seed"] == 4 and mc["react_within_laps"] == 2
    labels = [s["strategy"] for s in mc["strategies"]]
    assert labels[-1] == "given 7"
    assert sum(s["win_probability"] for s in mc["strategies"]) == pytest.approx(1.0)
    for name in ("mc_strategies.csv", "mc_races.csv", "mc_races.parquet", "mc_race_time.png"):
        assert (out / name).is_file(), name
    import pandas as pd

    races = pd.read_parquet(out / "mc_races.parquet")
    assert len(races) == 600 and list(races.columns[:4]) == ["draw", "sc_laps", "vsc_laps",
                                                             "fail_lap"]
    assert races.equals(pd.read_csv(out / "mc_races.csv")) or np.allclose(
        races.to_numpy(float), pd.read_csv(out / "mc_races.csv").to_numpy(float))
    # the same seed again, the same races
    again = tmp_path / "again"
    assert main(args[:-3] + ["--out", str(again), "--json"]) == 0
    capsys.readouterr()
    assert pd.read_parquet(again / "mc_races.parquet").equals(races)


@pytest.mark.parametrize("extra, message", [
    (["--seed", "3"], "option --seed: seed: 3: is for a Monte Carlo race"),
    (["--react-sc", "2"], "option --react-sc: react_sc: 2: is for a Monte Carlo race"),
    (["--set", "monte_carlo.sc_lap_factor=1.5"],
     "option --set: monte_carlo.sc_lap_factor: 1.5: is a Monte Carlo setting"),
    (["--monte-carlo", "10", "--strategy", "all"], "not with --strategy all"),
    (["--monte-carlo", "0"], "option --monte-carlo: monte_carlo: 0: must be an integer >= 1"),
    (["--monte-carlo", "10", "--serial", "--set", "monte_carlo.sc_lap_factor=0.5"],
     "option --set: monte_carlo.sc_lap_factor: 0.5: outside the range 1 to 3"),
    (["--monte-carlo", "10", "--serial", "--workers", "2"], "option --workers"),
    (["--monte-carlo", "10", "--serial", "--mc-strategy", "x"], "option --mc-strategy"),
])
def test_race_monte_carlo_refuses_bad_options_in_one_line(tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    code = main(["race", "--track", "two-straights", "--step", "5", "--laps", "8", "--out",
                 str(out)] + extra)
    err = capsys.readouterr().err
    assert code == 2
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1 and message in lines[0], err
    assert not out.exists()
