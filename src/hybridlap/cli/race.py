"""``hybridlap race``: the whole race and the pit stop optimiser (Figs. 17-22)."""

from __future__ import annotations

import argparse
import time
import typing
from pathlib import Path

import numpy as np

from ..exceptions import ConfigError, input_error
from ..optimisers import pso as pso_opt
from ..race.lap_table import STRATEGIES
from ..race.settings import RaceSettings
from ..track.model import PIT_SPEED_LIMIT
from ..units import MS_TO_KMH, format_race_time
from ..validation import check_option
from .options import (add_cluster_arguments, add_kers_group_arguments, add_output_arguments,
                      add_report_argument, choice_option, cluster_options, drop_unkept_plots,
                      integer, integer_option, load_car_and_track, load_kers_options, number,
                      overrides_of, positive_option, ranged_option, settings_record)
from .output import (EXIT_OK, check_output_target, emit_json, print_frame, progress_bar,
                     progress_eta, rich_console, staged_output, write_csv, write_json)
from .registry import subcommand


DEFAULT_RACE_OUT = Path("hybridlap-out") / "race"

RACE_STRATEGIES = STRATEGIES + ("all",)

RACE_METHODS = pso_opt.METHODS

MAX_BRUTE_FORCE_STOPS = 10
"""Most stops ``--stops`` accepts for the brute force (its strategies grow as laps^stops)."""

RACE_FILES = ("race_laps.csv", "strategies.csv", "best_by_stops.csv", "lap_table.csv",
              "summary.json", "race_laps.png", "fig18_one_stop.png", "fig19_two_stop.png",
              "fig20_race_fuel.png", "fig21_22_kers_strategies.png", "kers_strategies.csv",
              "mc_strategies.csv", "mc_races.csv", "mc_races.parquet", "mc_race_time.png",
              "report.html")

MC_OPTIONS = ("seed", "mc_strategy", "react_sc", "scheduler", "workers", "serial")
"""The options of a Monte Carlo race only: refused without --monte-carlo."""


def _race_arguments(parser: argparse.ArgumentParser) -> None:
    add_kers_group_arguments(parser)
    group = parser.add_argument_group("race")
    d, fields = pso_opt.DEFAULTS, RaceSettings.model_fields
    group.add_argument("--strategy", default=d.strategy, metavar="S",
                       help="KERS use on every lap: none, fco (least fuel), lto (fastest "
                            "lap) or all (the three, compared; Figs. 21-22) (default "
                            f"{d.strategy})")
    group.add_argument("--laps", type=integer, default=None, metavar="N",
                       help="race laps (default: the least whole number over "
                            f"{fields['race_distance_km'].default:g} km)")
    group.add_argument("--stops", type=integer, default=None, metavar="K",
                       help="most stops to search: brute force 1..K (default "
                            f"{max(d.brute_force_stops)}), exact 0..K (default and at most "
                            f"{pso_opt.MAX_STOPS})")
    bf_stops = " and ".join(f"{k}-" for k in d.brute_force_stops)[:-1]
    group.add_argument("--method", default=d.method, metavar="M",
                       help=f"brute-force (the paper's PSO: every {bf_stops}-stop strategy "
                            "raced" + ("; default" if d.method == "brute-force" else "")
                            + ") or exact (dynamic programming over stints"
                            + ("; default" if d.method == "exact" else "") + ")")
    group.add_argument("--reserve-step", type=number, default=None, metavar="KG",
                       help="exact method: also choose the fuel each stint ends with, on "
                            f"this grid up to {d.reserve_max:g} kg above the minimum (default: "
                            "every stint ends at the minimum, as in the brute force)")
    group.add_argument("--settings", default=None, metavar="FILE",
                       help="race settings TOML (keys of hybridlap.race.RaceSettings: "
                            "tank_kg, min_fuel_kg, refuel_rate_l_s, fuel_density_kg_l, "
                            "tyre_change_s, stop_allowance_s, pit_speed_kmh, pit_model, "
                            "[[compounds]], two_compounds)")
    group.add_argument("--tank", type=number, default=None, metavar="KG",
                       help="fuel tank capacity [kg] (default the car's)")
    group.add_argument("--min-fuel", type=number, default=None, metavar="KG",
                       help="fuel that must be left at every lap's end [kg] (default "
                            f"{fields['min_fuel_kg'].default:g})")
    group.add_argument("--pit-speed", type=number, default=None, metavar="KMH",
                       help="pit-lane speed limit [km/h] (default the track's, "
                            f"{PIT_SPEED_LIMIT * MS_TO_KMH:g})")
    exact = fields["pit_model"].default == "exact"
    group.add_argument("--pit-model", default=None, metavar="M",
                       help="pit-stop lap: exact (simulated" + ("; default" if exact else "")
                            + ") or approximate (the paper's closed form"
                            + ("" if exact else "; default") + ")")
    mc = parser.add_argument_group("Monte Carlo race (after Heilmeier et al. 2020; the "
                                   "[monte_carlo] settings, --set monte_carlo.KEY=VALUE)")
    mc.add_argument("--monte-carlo", type=int, default=None, metavar="N",
                    help="race the best strategy of each number of stops (and every "
                         "--mc-strategy) over N random draws of safety cars, virtual safety "
                         "cars, lap-time noise, pit-stop times and failures, the same draws "
                         "for every strategy; on Dask (a LocalCluster by default)")
    mc.add_argument("--seed", type=int, default=None, metavar="S",
                    help="the draws' seed: the same seed gives the same races on any number "
                         "of workers (default: a fresh one, recorded in summary.json)")
    mc.add_argument("--mc-strategy", action="append", default=None, metavar="LAPS",
                    help="also race this strategy: its stop laps, e.g. 22,44 (none for no "
                         "stop), /soft,hard,... for the compounds; every stint fuelled to end "
                         "at the minimum (repeatable)")
    mc.add_argument("--react-sc", type=int, default=None, metavar="K",
                    help="pit under a safety car when the planned stop is at most K laps "
                         "away (default the settings' react_within_laps, 0: never)")
    add_cluster_arguments(parser)
    add_output_arguments(parser, DEFAULT_RACE_OUT)
    add_report_argument(parser)


def race_settings_from(args: argparse.Namespace):
    """The validated race settings from ``--settings`` and the command-line options."""
    from ..config import read_toml
    from ..race.settings import race_settings

    values: dict = {}
    source = "race options"
    if args.settings is not None:
        path = Path(args.settings)
        if not path.is_file():
            raise input_error(ConfigError, "option --settings", "settings", str(path),
                              "no such file")
        values = read_toml(path, str(path), ConfigError)
        source = str(path)
    for option, key in (("laps", "laps"), ("tank", "tank_kg"), ("min_fuel", "min_fuel_kg"),
                        ("pit_speed", "pit_speed_kmh"), ("pit_model", "pit_model")):
        value = getattr(args, option)
        if value is not None:
            if option != "pit_model":
                value = check_option(value, option, f"option --{option.replace('_', '-')}",
                                     key)
            values[key] = value
    settings = race_settings(values, source)
    over = overrides_of(args)
    if not over.of("race"):
        return settings
    return race_settings(over.race_values(values), "option --set")


def solve_race(car, track, strategy: str, layout, rules, settings, method: str, stops,
               reserve_step=None):
    """Build the race problem and solve it, with progress bars on a terminal."""
    from ..optimisers.pso import RaceProblem

    with progress_eta(f"race, {strategy}") as progress:
        task = progress.add_task("tables", total=None)

        def tables(label: str, count: int) -> None:
            progress.update(task, description=f"{strategy}: {label} table", completed=count)

        problem = RaceProblem(car, track, strategy, layout, rules, settings, progress=tables)

        def report(done: int, total: int) -> None:
            progress.update(task, description=f"{strategy}: brute force", completed=done,
                            total=total)

        return problem.solve(method, stops, progress=report if method == "brute-force"
                             else None, reserve_step=reserve_step)


def race_stops(args: argparse.Namespace, method: str) -> tuple[int, ...]:
    """The stop counts to search: ``0..--stops`` (exact) or ``1..--stops`` (brute force),
    default the optimiser's (:func:`hybridlap.optimisers.pso.default_stops`)."""
    if args.stops is None:
        return None            # the optimiser's default, fitted to the race's laps
    top = pso_opt.MAX_STOPS if method == "exact" else MAX_BRUTE_FORCE_STOPS
    k = ranged_option(args.stops, "stops")
    k = integer_option(k, "stops", 0 if method == "exact" else 1)
    if k > top:
        raise input_error(ConfigError, "option --stops", "stops", k,
                          f"must be at most {top} for --method {method}")
    return tuple(range(0 if method == "exact" else 1, k + 1))


@subcommand("race", "the whole race and the pit stop optimiser (PSO): stops, fuel loads, "
            "race time and fuel", _race_arguments,
            settings=("car", "kers", "rules", "race"))
def cmd_race(args: argparse.Namespace) -> int:
    """Race simulation and pit stop optimisation (SAE 2008-01-2964, Figs. 17-22).

    Builds the lap tables against fuel for the KERS strategy (none, FCO or
    LTO), the standing start and the pit-stop lap, then searches the
    strategies: --method brute-force races every 1- and 2-stop strategy (the
    paper's PSO); --method exact finds the best for 0-4 stops by dynamic
    programming. Every stint carries just the fuel it burns, unless
    --reserve-step lets the exact method choose what it ends with. --strategy all
    does the three KERS strategies and compares them (Figs. 21-22).

    Writes into --out: race_laps.csv (the best strategy lap by lap),
    strategies.csv (every strategy evaluated), best_by_stops.csv,
    lap_table.csv (the flying lap table), summary.json and the plots
    race_laps.png and, for the brute force, fig18_one_stop.png,
    fig19_two_stop.png and fig20_race_fuel.png; with --strategy all also
    kers_strategies.csv and fig21_22_kers_strategies.png.
    """
    target = Path(args.out)
    check_output_target(target, RACE_FILES)
    strategy = choice_option(args.strategy, "strategy", RACE_STRATEGIES)
    method = choice_option(args.method, "method", RACE_METHODS)
    if args.pit_model is not None:
        choice_option(args.pit_model, "pit-model",
                      typing.get_args(RaceSettings.model_fields["pit_model"].annotation))
    stops = race_stops(args, method)
    monte_carlo = _monte_carlo_options(args, strategy)
    settings = race_settings_from(args)
    layout, rules = load_kers_options(args)
    car, track = load_car_and_track(args)
    t0 = time.perf_counter()
    names = ("none", "fco", "lto") if strategy == "all" else (strategy,)
    reserve = None
    if args.reserve_step is not None:
        reserve = ranged_option(args.reserve_step, "reserve-step")
        if method != "exact":
            raise input_error(ConfigError, "option --reserve-step", "reserve_step", reserve,
                              "needs --method exact")
    results = {name: solve_race(car, track, name, layout, rules, settings, method, stops,
                                reserve) for name in names}
    main = results[names[-1] if strategy == "all" else strategy]
    mc_result = None
    if monte_carlo is not None:
        mc_result = run_monte_carlo(main, args, monte_carlo)
    wall = time.perf_counter() - t0
    summary = dict(main.summary())
    summary["wall_time_s"] = round(wall, 3)
    if mc_result is not None:
        summary["monte_carlo"] = mc_result.summary()
    comparison = None
    if strategy == "all":
        comparison = pso_opt.compare_strategies(results)
        summary["strategies"] = {n: r.summary() for n, r in results.items()}
    summary["output_dir"] = str(target.absolute())
    summary["settings_changed"] = settings_record(args)
    plots = not args.no_plots
    with staged_output(target, owned=RACE_FILES) as folder:
        write_csv(main.to_frame(), folder / "race_laps.csv")
        write_csv(main.strategies_frame(), folder / "strategies.csv")
        write_csv(main.by_stops_frame(), folder / "best_by_stops.csv")
        write_csv(main.lap_table_frame(), folder / "lap_table.csv")
        if comparison is not None:
            write_csv(pso_opt.strategy_text(comparison), folder / "kers_strategies.csv")
        if mc_result is not None:
            write_csv(mc_result.strategies_frame(), folder / "mc_strategies.csv")
            races = mc_result.races_frame()
            write_csv(races, folder / "mc_races.csv")
            races.to_parquet(folder / "mc_races.parquet", index=False)
        write_json(folder / "summary.json", summary)
        if plots or args.report:
            from .. import plotting

            plotting.save(plotting.plot_race_laps(main), folder / "race_laps.png")
            if method == "brute-force":
                figs = plotting.plot_race_strategies(main)
                feasible = main.strategies[main.strategies["feasible"]]
                names_png = [f for k, f in ((1, "fig18_one_stop.png"), (2, "fig19_two_stop.png"))
                             if (feasible["stops"] == k).any()] + ["fig20_race_fuel.png"]
                for fig, name in zip(figs, names_png):
                    plotting.save(fig, folder / name)
            if comparison is not None:
                plotting.save(plotting.plot_race_comparison(results),
                              folder / "fig21_22_kers_strategies.png")
            if mc_result is not None:
                plotting.save(mc_result.plot(), folder / "mc_race_time.png")
        figures = {n: folder / n for n in RACE_FILES
                   if n.endswith(".png") and (folder / n).is_file()}
        if args.report:
            from ..report import race_report

            race_report(main, summary, figures, comparison).write(folder / "report.html")
        drop_unkept_plots(folder, figures, plots)
    if args.json:
        emit_json(summary)
    else:
        _print_race(results, summary, comparison, plots)
        if mc_result is not None:
            _print_monte_carlo(mc_result)
    return EXIT_OK


def _monte_carlo_options(args: argparse.Namespace, strategy: str):
    """The checked ``--monte-carlo`` options, or None for a deterministic race (whose
    Monte Carlo options, and --set monte_carlo.*, are refused)."""
    if args.monte_carlo is None:
        for option in MC_OPTIONS:
            value = getattr(args, option)
            if value not in (None, False):
                name = option.replace("_", "-")
                raise input_error(ConfigError, f"option --{name}", option, value,
                                  "is for a Monte Carlo race: give --monte-carlo N")
        for s in overrides_of(args).of("race"):
            if s.path[0] == "monte_carlo":
                raise input_error(ConfigError, "option --set", s.name, s.value,
                                  "is a Monte Carlo setting: give --monte-carlo N")
        return None
    samples = integer_option(args.monte_carlo, "monte-carlo", 1)
    if strategy == "all":
        raise input_error(ConfigError, "option --monte-carlo", "monte_carlo", samples,
                          "races one KERS strategy; not with --strategy all")
    if args.seed is not None:
        integer_option(args.seed, "seed", 0)
    react = None
    if args.react_sc is not None:
        from ..race.montecarlo import react_window

        react = react_window(integer_option(args.react_sc, "react-sc", 1))
    scheduler, workers, _ = cluster_options(args, "hybridlap race --monte-carlo")
    from ..cluster import require_parquet

    require_parquet("hybridlap race --monte-carlo")
    return {"samples": samples, "seed": args.seed, "react": react, "scheduler": scheduler,
            "workers": workers}


def run_monte_carlo(main, args: argparse.Namespace, options: dict):
    """Race the optimiser's best strategy of each number of stops and every
    ``--mc-strategy`` over the draws (:mod:`hybridlap.race.montecarlo`)."""
    from ..race.model import Strategy
    from ..race.montecarlo import MonteCarloProblem, parse_strategy, strategy_label

    model = main.problem.model
    strategies, labels = [], []
    for row in main.by_stops.itertuples():
        if row.feasible:
            s = Strategy(tuple(int(x) for x in row.stop_laps),
                         tuple(float(x) for x in row.fuel_loads_kg), tuple(row.compounds))
            strategies.append(s)
            labels.append(strategy_label(s))
    for text in args.mc_strategy or ():
        s = parse_strategy(model, text)
        strategies.append(s)
        labels.append(strategy_label(s, user=True))
    problem = MonteCarloProblem(model, strategies, labels, react_within_laps=options["react"])
    with progress_bar() as bar:
        task = bar.add_task("Monte Carlo", total=options["samples"])

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        return problem.run(options["samples"], options["seed"], options["scheduler"],
                           options["workers"], progress)


def _print_monte_carlo(result) -> None:
    frame = result.strategies_frame()
    sm = result.summary()
    print_frame(frame, f"Monte Carlo race \u2014 {result.samples:,} draws, seed {result.seed} "
                       "(the same draws for every strategy)", [
        ("strategy", "strategy", "{}"), ("green_race_time_s", "no events\n[s]", "{:.3f}"),
        ("mean_race_time_s", "mean\n[s]", "{:.3f}"), ("std_race_time_s", "std\n[s]", "{:.3f}"),
        ("p05_race_time_s", "5 %\n[s]", "{:.3f}"), ("p95_race_time_s", "95 %\n[s]", "{:.3f}"),
        ("win_probability", "wins", "{:.1%}"),
        ("expected_loss_s", "expected loss\nvs best [s]", "{:.3f}")],
        caption=f"finished {sm['finished_probability']:.1%}; SC in "
                f"{sm['sc_probability'] or 0:.1%}, VSC in {sm['vsc_probability'] or 0:.1%} of "
                f"the races; {result.runtime:.2f} s on {result.where} ({result.workers} "
                f"workers, {result.tasks} tasks)")


def _print_race(results: dict, sm: dict, comparison, plots: bool) -> None:
    console = rich_console(min_width=110)
    for name, result in results.items():
        table = result.by_stops.copy()
        table["stop_laps"] = [", ".join(str(x) for x in v) or "-" for v in table["stop_laps"]]
        table["fuel_loads_kg"] = [" / ".join(f"{x:.1f}" for x in v) or "-"
                                  for v in table["fuel_loads_kg"]]
        table["race_time"] = [format_race_time(t) if np.isfinite(t) else "infeasible"
                              for t in table["race_time_s"]]
        table["gap"] = [f"{t - result.race_time:+.3f}" if np.isfinite(t) else "-"
                        for t in table["race_time_s"]]
        table["race_fuel"] = [f"{f:.2f}" if np.isfinite(f) else "-"
                              for f in table["race_fuel_kg"]]
        print_frame(table, f"best strategies \u2014 {sm['car']} on {sm['track']}, "
                            f"{result.problem.laps} laps, KERS strategy {name}, "
                            f"{result.method}", [
            ("stops", "stops", "{:.0f}"), ("stop_laps", "stop laps", "{}"),
            ("fuel_loads_kg", "fuel loads\n[kg]", "{}"), ("race_time", "race time", "{}"),
            ("gap", "gap\n[s]", "{}"), ("race_fuel", "race fuel\n[kg]", "{}")],
            caption=f"{len(result.strategies):,} strategies in {result.runtime:.3f} s; lap "
                    f"tables in {result.table_runtime:.2f} s")
    main = results[list(results)[-1]]
    laps = main.laps.copy()
    laps["pit"] = ["pit" if p else "" for p in laps["pit"]]
    print_frame(laps, f"lap by lap \u2014 {main.best.describe()}", [
        ("lap", "lap", "{:.0f}"), ("lap_time_s", "lap time\n[s]", "{:.3f}"),
        ("mass_kg", "mass\n[kg]", "{:.1f}"), ("fuel_start_kg", "fuel\n[kg]", "{:.2f}"),
        ("fuel_used_kg", "burnt\n[kg]", "{:.3f}"),
        ("kers_released_kj", "KERS\n[kJ]", "{:.0f}"), ("pit", "pit", "{}")])
    if comparison is not None:
        print_frame(comparison, "KERS strategies over the race (Figs. 21-22)", [
            ("strategy", "strategy", "{}"), ("stops", "stops", "{:.0f}"),
            ("race_time_s", "race time\n[s]", "{:.3f}"),
            ("race_time_vs_none_s", "vs none\n[s]", "{:+.3f}"),
            ("race_fuel_kg", "race fuel\n[kg]", "{:.2f}"),
            ("race_fuel_vs_none_kg", "vs none\n[kg]", "{:+.3f}")])
    chk = sm["pit_model_check"]
    console.print(f"pit losses of the best strategy: exact {chk['exact_s']:.3f} s, paper's "
                  f"approximation {chk['approximate_s']:.3f} s ({chk['difference_s']:+.3f} s)")
    console.print(f"wrote race_laps.csv, strategies.csv, best_by_stops.csv, lap_table.csv, "
                  f"summary.json{' and the plots' if plots else ''} to {sm['output_dir']}")
