"""``hybridlap lto``: the lap time optimiser (Chart 1)."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ..exceptions import ConfigError, input_error
from ..optimisers import energy as energy_opt
from ..optimisers import lto as lto_opt
from ..units import format_lap_time
from .options import (integer, number, ranged_option, add_kers_group_arguments, add_report_argument, drop_unkept_plots, add_output_arguments, choice_option,
                      integer_option, load_car_and_track, load_kers_options, positive_option,
                      settings_record)
from .output import (write_csv, EXIT_OK, check_output_target, rich_console, emit_json, print_frame,
                     progress_eta, quantity_table, staged_output, write_json)
from .registry import subcommand


DEFAULT_LTO_OUT = Path("hybridlap-out") / "lto"

LTO_FILES = ("lto_channels.csv", "zones.csv", "heuristics.csv", "summary.json", "plan.txt",
             "lto.png", "report.html")
ENERGY_FILES = ("energy_channels.csv", "zones.csv", "summary.json", "plan.csv", "energy.png")
"""What ``hybridlap lto --mode`` writes."""


def plan_text(result) -> str:
    """The LTO's best plan as a ``--plan`` text: every zone's share of the lap energy
    (17 significant digits, so that it reads back to the same budgets), with the
    exact method's within-zone choice (``lto:``) or as plain shares (brute force)."""
    plan = result.plan
    head = "lto" if plan.skip_saturated else "shares"
    items = [f"{int(z)}={float(s)!r}" for z, s in zip(plan.zones, plan.shares)]
    return f"{head}:" + ",".join(items)


def _lto_arguments(parser: argparse.ArgumentParser) -> None:
    add_kers_group_arguments(parser)
    group = parser.add_argument_group("lap time optimiser")
    d = lto_opt.DEFAULTS
    group.add_argument("--method", default=d.method, metavar="M",
                       help="brute-force (the paper's: every split of the energy over the "
                            "--zones longest zones in steps of --energy-unit"
                            + ("; default" if d.method == "brute-force" else "")
                            + ") or exact (an allocation over all zones at --resolution"
                            + ("; default" if d.method == "exact" else "") + ")")
    group.add_argument("--zones", type=integer, default=None, metavar="N",
                       help=f"brute force: number of longest traction zones (default {d.zones})")
    unit_pct = d.energy_unit * 100.0
    group.add_argument("--energy-unit", type=number, default=None, metavar="PCT",
                       help="brute force: energy step as a %% of the lap limit; must divide "
                            f"100 (default {unit_pct:g})")
    resolution_kj = d.resolution / 1e3
    group.add_argument("--resolution", type=number, default=None, metavar="KJ",
                       help=f"exact method: energy grid [kJ] (default {resolution_kj:g})")
    e = energy_opt.DEFAULTS
    group.add_argument("--mode", default=None, metavar="M",
                       help="energy management with deployment and harvesting chosen "
                            "together (the 2014 and 2026 rules): qualifying (from "
                            "--initial-soc, default a full store, ending anywhere) or "
                            "sustaining (ending where it started; the start is chosen unless "
                            "--initial-soc is given); deployment budgets on --resolution "
                            f"(default {e.unit / 1e3:g} kJ with --mode)")
    group.add_argument("--initial-soc", type=number, default=None, metavar="X",
                       help="with --mode: state of charge at the start, 0..1")
    group.add_argument("--laps", type=integer, default=None, metavar="N",
                       help="with --mode: a stint of N laps with the store carried from lap "
                            "to lap (the stint DP over the energy optimiser's lap tables); "
                            "sustaining ends the stint where it started")
    group.add_argument("--state-resolution", type=number, default=None, metavar="KJ",
                       help="with --mode: the stored-energy grid of the programme [kJ] "
                            f"(default {e.state_unit / 1e3:g})")
    group.add_argument("--workers", type=integer, default=None, metavar="N",
                       help="brute force: processes (default the machine's cores)")
    group.add_argument("--compare-heuristics", action="store_true",
                       help="also run the rules of thumb FCFB (first come first boost: full "
                            "power from the lap's first traction point until the energy is "
                            "spent), LS (lowest speed: the slowest traction segments first) "
                            "and LBP (longest to braking point: the segments with the most "
                            "time left before the next braking first) and the exact method, "
                            "and compare their lap times")
    add_output_arguments(parser, DEFAULT_LTO_OUT)
    add_report_argument(parser)


METHOD_OPTIONS = {"brute-force": ("zones", "energy_unit", "workers"),
                  "exact": ("resolution",)}
"""The options that only one method reads; given with the other they are refused."""


def _refuse_ignored(args: argparse.Namespace, method: str) -> None:
    """A one-line ConfigError for an option that ``method`` would ignore."""
    for other, options in METHOD_OPTIONS.items():
        if other == method:
            continue
        for option in options:
            value = getattr(args, option)
            if option == "resolution" and args.compare_heuristics:
                continue        # the comparison runs the exact method too
            if value is not None:
                raise input_error(ConfigError, f"option --{option.replace('_', '-')}", option,
                                  value, f"is only for --method {other}; --method {method} "
                                         "does not use it")


def _lto_options(args: argparse.Namespace) -> dict:
    """The validated LTO options as ``LTOProblem`` keywords, plus ``method``."""
    d = lto_opt.DEFAULTS
    method = choice_option(args.method, "method", lto_opt.METHODS)
    _refuse_ignored(args, method)
    zones = ranged_option(d.zones if args.zones is None else args.zones, "zones")
    unit = d.energy_unit * 100.0 if args.energy_unit is None else args.energy_unit
    unit = ranged_option(unit, "energy-unit")
    if abs(100.0 / unit - round(100.0 / unit)) > 1e-9:
        raise input_error(ConfigError, "option --energy-unit", "energy_unit", unit,
                          "must be a percentage that divides 100 (e.g. 5, 10, 20, 25, 50)")
    resolution = ranged_option(d.resolution / 1e3 if args.resolution is None
                               else args.resolution, "resolution") * 1e3
    workers = None if args.workers is None else ranged_option(args.workers, "workers")
    return {"method": method, "zones": zones, "energy_unit": unit / 100.0,
            "resolution": resolution, "workers": workers}


def solve_lto(problem, method: str):
    """``problem.solve(method)``, with a progress bar on a terminal for the brute force."""
    if method != "brute-force":
        return problem.solve(method)
    with progress_eta("brute force") as progress:
        task = progress.add_task("brute force", total=None)

        def report(done: int, total: int) -> None:
            progress.update(task, completed=done, total=total)

        return problem.solve(method, progress=report)


@subcommand("lto", "lap time optimiser: the KERS energy per traction zone for the fastest "
            "lap (Chart 1)", _lto_arguments,
            settings=("car", "kers", "rules"))
def cmd_lto(args: argparse.Namespace) -> int:
    """Lap time optimisation (SAE 2008-01-2964).

    --method brute-force is the paper's: the lap's KERS energy is split over
    the --zones longest traction zones in steps of --energy-unit % and every
    split is simulated as a full lap (deploying at maximum power from each
    zone's start), in parallel, with a progress bar on a terminal. --method
    exact shares the energy over all the zones by a dynamic programme on each
    zone's time-against-energy curve at --resolution kJ.

    Writes into --out: lto_channels.csv (one row per segment: speed with and
    without KERS, KERS force and power, store energy and state of charge),
    zones.csv (the paper's Chart 1: zone, energy share and kJ, start speed,
    length), summary.json, plan.txt (the best plan, which hybridlap lap --plan
    plan.txt replays to the same lap), lto.png and, with --compare-heuristics,
    heuristics.csv (FCFB, LS, LBP, the result and the exact optimum).
    """
    from ..optimisers.lto import LTOProblem

    if args.mode is not None:
        return _energy_lto(args)
    for option in ("initial_soc", "state_resolution", "laps"):
        if getattr(args, option) is not None:
            raise input_error(ConfigError, f"option --{option.replace('_', '-')}", option,
                              getattr(args, option), "is only for --mode")
    target = Path(args.out)
    check_output_target(target, LTO_FILES)
    opts = _lto_options(args)
    method = opts.pop("method")
    layout, rules = load_kers_options(args)
    car, track = load_car_and_track(args)
    problem = LTOProblem(car, track, kers=layout, rules=rules, **opts)
    result = solve_lto(problem, method)
    comparison = result.compare_heuristics() if args.compare_heuristics else None
    summary = dict(result.summary())
    zones = result.zone_frame()
    summary["zones_used"] = [int(z) for z in result.zone_numbers] if method == "brute-force" \
        else int(len(problem.zone_table))
    summary["chart1"] = zones.round(4).to_dict(orient="records")
    if comparison is not None:
        summary["heuristics"] = comparison.round(4).to_dict(orient="records")
    summary["step_m"] = float(track.step)
    summary["output_dir"] = str(target.absolute())
    summary["settings_changed"] = settings_record(args)
    plots = not args.no_plots
    with staged_output(target, owned=LTO_FILES) as folder:
        write_csv(result.to_frame(), folder / "lto_channels.csv")
        write_csv(zones, folder / "zones.csv")
        if comparison is not None:
            write_csv(comparison, folder / "heuristics.csv")
        write_json(folder / "summary.json", summary)
        (folder / "plan.txt").write_text(plan_text(result) + "\n", encoding="utf-8")
        if plots or args.report:
            from .. import plotting

            plotting.save(plotting.plot_lto(result, comparison), folder / "lto.png")
        if args.report:
            from ..report import lto_report

            lto_report(result, summary, zones, comparison,
                       {"lto.png": folder / "lto.png"}).write(folder / "report.html")
        drop_unkept_plots(folder, ["lto.png"], plots)
    if args.json:
        emit_json(summary)
    else:
        _print_lto(result, summary, zones, comparison, plots)
    return EXIT_OK


def _print_lto(result, sm: dict, zones, comparison, plots: bool) -> None:
    console = rich_console(min_width=100)
    rows = [
        ("method", sm["method"], ""),
        ("lap time", format_lap_time(result.lap_time), "m:ss.sss"),
        ("lap time, KERS off", format_lap_time(result.lap_time_no_kers),
         "m:ss.sss (same car and mass)"),
        ("KERS gain", f"{result.gain:+.3f}", "s"),
        ("KERS released", f"{sm['kers_released_kj']:.1f}", "kJ"),
        ("laps simulated", f"{sm['laps_simulated']:,}",
         f"(+ {sm['zone_runs']:,} zone runs)" if sm["zone_runs"] else ""),
        ("runtime", f"{result.runtime:.3f}", "s"),
    ]
    console.print(quantity_table(f"lap time optimisation \u2014 {sm['car']} on {sm['track']}, "
                                 f"KERS {sm['kers']}, {sm['rules']}", rows))
    print_frame(zones, "KERS energy per traction zone (Chart 1)", [
        ("zone", "zone", "{:.0f}"), ("kers_energy_pct", "KERS energy\n[%]", "{:.1f}"),
        ("kers_energy_kj", "KERS energy\n[kJ]", "{:.1f}"),
        ("start_speed_kmh", "start speed\n[km/h]", "{:.1f}"),
        ("length_m", "length\n[m]", "{:.0f}"), ("start_distance_m", "starts at\n[m]", "{:.0f}")])
    if comparison is not None:
        print_frame(comparison, "rules of thumb against the optimum", [
            ("strategy", "strategy", "{}"), ("lap_time_s", "lap time\n[s]", "{:.3f}"),
            ("gain_s", "gain vs\nKERS off [s]", "{:+.3f}"),
            ("vs_exact_s", "vs exact\noptimum [s]", "{:+.3f}"),
            ("released_kj", "released\n[kJ]", "{:.1f}")])
    files = "lto_channels.csv, zones.csv" + (", heuristics.csv" if comparison is not None
                                             else "") + ", summary.json, plan.txt"
    console.print(f"wrote {files}{', lto.png' if plots else ''} to {sm['output_dir']}")


def _energy_options(args: argparse.Namespace) -> dict:
    """The validated ``--mode`` options as ``EnergyProblem`` keywords."""
    d = energy_opt.DEFAULTS
    mode = choice_option(args.mode, "mode", energy_opt.MODES)
    if args.method != lto_opt.DEFAULTS.method:
        raise input_error(ConfigError, "option --method", "method", args.method,
                          "is not for --mode (the energy optimiser is its own method)")
    for option in ("zones", "energy_unit", "workers"):
        if getattr(args, option) is not None:
            raise input_error(ConfigError, f"option --{option.replace('_', '-')}", option,
                              getattr(args, option), "is not for --mode")
    if args.compare_heuristics:
        raise input_error(ConfigError, "option --compare-heuristics", "compare_heuristics",
                          True, "is not for --mode (its baselines are always compared)")
    unit = d.unit if args.resolution is None else ranged_option(args.resolution,
                                                                "resolution") * 1e3
    state = d.state_unit if args.state_resolution is None else ranged_option(
        args.state_resolution, "resolution") * 1e3
    soc = None if args.initial_soc is None else ranged_option(args.initial_soc, "initial-soc")
    return {"mode": mode, "unit": unit, "state_unit": state, "soc_start": soc}


def _energy_lto(args: argparse.Namespace) -> int:
    """``hybridlap lto --mode``: the energy optimiser (:mod:`hybridlap.optimisers.energy`)."""
    from ..optimisers.energy import EnergyProblem

    target = Path(args.out)
    check_output_target(target, ENERGY_FILES)
    opts = _energy_options(args)
    layout, rules = load_kers_options(args)
    car, track = load_car_and_track(args)
    if args.laps is not None:
        return _energy_stint(args, car, track, layout, rules, opts, target)
    problem = EnergyProblem(car, track, kers=layout, rules=rules, **opts)
    result = problem.solve()
    summary = dict(result.summary())
    zones = result.zone_frame()
    summary["zones"] = zones.round(4).to_dict(orient="records")
    summary["step_m"] = float(track.step)
    # the exact start, so that the plan replays to the same lap (hybridlap lap --plan)
    summary["initial_soc"] = float(result.soc_start)
    summary["replay"] = (f"hybridlap lap --car {args.car} --track {args.track} --step "
                         f"{args.step!r} --kers {result.problem.lto.layout.name} --rules "
                         f"{result.problem.lto.rule_set.name} --plan plan.csv --initial-soc "
                         f"{float(result.soc_start)!r}")
    summary["output_dir"] = str(target.absolute())
    summary["settings_changed"] = settings_record(args)
    plots = not args.no_plots
    with staged_output(target, owned=ENERGY_FILES) as folder:
        write_csv(result.to_frame(), folder / "energy_channels.csv")
        write_csv(zones, folder / "zones.csv")
        write_json(folder / "summary.json", summary)
        result.write_plan(folder / "plan.csv")
        if plots:
            from .. import plotting

            plotting.save(plotting.plot_energy_strategy(result.lap), folder / "energy.png")
        drop_unkept_plots(folder, ["energy.png"], plots)
    if args.json:
        emit_json(summary)
    else:
        _print_energy(result, summary, zones, plots)
    return EXIT_OK


def _print_energy(result, sm: dict, zones, plots: bool) -> None:
    console = rich_console(min_width=100)
    by = sm["harvested_by_mode_mj"]
    rows = [
        ("mode", sm["mode"], ""),
        ("lap time", format_lap_time(result.lap_time), "m:ss.sss"),
        ("lap time, no deployment", format_lap_time(sm["lap_time_no_kers_s"]),
         "m:ss.sss (same car, store idle)"),
        ("deployed", f"{sm['deployed_mj']:.3f}", "MJ at the wheels"),
        ("harvested", f"{sm['harvested_mj']:.3f}",
         f"MJ (braking {by['braking']:.3f}, super-clip {by['superclip']:.3f}, "
         f"lift-and-coast {by['lift_coast']:.3f})"),
        ("super-clipping", f"{sm['superclip_m']:.0f}", "m"),
        ("lift-and-coast", f"{sm['lift_coast_m']:.0f}", "m"),
        ("store", f"{sm['soc_start_mj']:.3f} \u2192 {sm['soc_end_mj']:.3f}", "MJ"),
        ("marginal value", f"{sm['marginal_s_per_mj']:.3f}", "s/MJ"),
        ("runtime", f"{result.runtime:.3f}", "s"),
    ]
    console.print(quantity_table(f"energy management \u2014 {sm['car']} on {sm['track']}, "
                                 f"{sm['rules']}", rows))
    print_frame(zones, "per traction zone", [
        ("zone", "zone", "{:.0f}"), ("net_mj", "net\n[MJ]", "{:+.3f}"),
        ("deployed_mj", "deployed\n[MJ]", "{:.3f}"), ("braking_mj", "braking\n[MJ]", "{:.3f}"),
        ("superclip_mj", "super-clip\n[MJ]", "{:.3f}"),
        ("lift_coast_mj", "lift\n[MJ]", "{:.3f}"),
        ("time_gained_s", "gained\n[s]", "{:+.3f}"),
        ("marginal_s_per_mj", "marginal\n[s/MJ]", "{:.3f}")])
    console.print(f"wrote energy_channels.csv, zones.csv, summary.json, plan.csv"
                  f"{', energy.png' if plots else ''} to {sm['output_dir']}")


STINT_FILES = ("stint_laps.csv", "summary.json")
"""What ``hybridlap lto --mode M --laps N`` writes."""


def _energy_stint(args, car, track, layout, rules, opts, target: Path) -> int:
    """``hybridlap lto --mode M --laps N``: the stint (:func:`hybridlap.optimisers.energy.
    energy_stint`)."""
    from ..optimisers.energy import energy_stint

    laps = ranged_option(args.laps, "laps")
    check_output_target(target, STINT_FILES)
    soc = opts.pop("soc_start")
    mode = opts.pop("mode")
    if args.state_resolution is None:
        opts.pop("state_unit")          # the stint's own, coarser default
    t0 = time.perf_counter()
    result, table_time = energy_stint(car, track, laps, kers=layout, rules=rules,
                                      soc_start=1.0 if soc is None else soc,
                                      sustain=mode == "sustaining", **opts)
    frame = result.to_frame()
    summary = dict(result.summary())
    summary.update({"car": car.name, "track": track.name, "mode": mode, "laps": laps,
                    "lap_time_s": round(float(np.mean(result.lap_times)), 6),
                    "total_time_s": round(float(result.total_time), 6),
                    "soc_start_mj": round(float(result.start_energy[0]) / 1e6, 4),
                    "soc_end_mj": round(float(result.end_energy[-1]) / 1e6, 4),
                    "table_time_s": round(table_time, 4),
                    "runtime_s": round(time.perf_counter() - t0, 4),
                    "output_dir": str(target.absolute()),
                    "settings_changed": settings_record(args)})
    with staged_output(target, owned=STINT_FILES) as folder:
        write_csv(frame, folder / "stint_laps.csv")
        write_json(folder / "summary.json", summary)
    if args.json:
        emit_json(summary)
    else:
        print_frame(frame, f"stint of {laps} laps \u2014 {car.name} on {track.name}, {mode}",
                    [(c, c, "{:.4g}") for c in frame.columns])
        rich_console().print(f"total {summary['total_time_s']:.3f} s; wrote stint_laps.csv, "
                             f"summary.json to {summary['output_dir']}")
    return EXIT_OK
