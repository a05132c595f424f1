"""``hybridlap lap``: one lap, its channels, zones, summary and plots."""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

from .. import __version__, simulate_lap
from ..exceptions import ConfigError, input_error
from ..kers import DEFAULT_PLAN
from ..units import FUEL_DENSITY, MS_TO_KMH, format_lap_time, fuel_litres
from .options import (integer, number, ranged_option, add_car_track_arguments, add_kers_arguments, add_output_arguments,
                      add_report_argument, drop_unkept_plots, load_car_and_track,
                      load_kers_options, settings_record)
from .output import write_csv, EXIT_OK, check_output_target, rich_console, emit_json, staged_output, write_json
from ..plausibility import warn_implausible
from .registry import subcommand

log = logging.getLogger("hybridlap")


DEFAULT_LAP_OUT = Path("hybridlap-out") / "lap"

LAP_PLOTS = ("speed", "track_map", "gear_rpm", "fuel_map", "braking_split")

KERS_PLOTS = ("state_of_charge",)
"""Plots written only when a KERS is fitted."""

POWER_UNIT_PLOTS = ("energy_strategy", "energy_balance")
"""Plots written for a lap under power-unit rules (a fuel-flow limit: fia-2014, fia-2026)."""

LAP_FILES = (("channels.csv", "zones.csv", "summary.json", "report.html")
             + tuple(f"{p}.png" for p in LAP_PLOTS + KERS_PLOTS + POWER_UNIT_PLOTS))
"""Every file that ``hybridlap lap`` owns in its output folder."""


def lap_summary(lap, output_dir: Path) -> dict:
    """``lap.summary()`` plus fuel volume, solver runtime and output folder."""
    summary = dict(lap.summary())
    summary["fuel_used_l"] = round(fuel_litres(lap.fuel_used), 5)
    summary["runtime_s"] = round(float(lap.runtime), 6)
    summary["compile_time_s"] = round(float(lap.compile_time), 3)
    summary["output_dir"] = str(output_dir.absolute())
    return summary


def _lap_table(lap, summary: dict, plots: bool):
    from rich.table import Table

    track = lap.track
    kind = "standing start" if lap.standing_start else "flying lap"
    table = Table(title=f"hybridlap {__version__} \u2014 {lap.car.name} on {track.name} ({kind})",
                  show_header=True, header_style="bold")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    rows = [
        ("lap time", format_lap_time(lap.lap_time), "m:ss.sss"),
        ("fuel used", f"{lap.fuel_used:.3f}", "kg"),
        ("", f"{summary['fuel_used_l']:.3f}",
         f"L (at {FUEL_DENSITY:g} kg/L)"),
        ("max speed", f"{lap.max_speed * MS_TO_KMH:.1f}", "km/h"),
        ("min speed", f"{lap.min_speed * MS_TO_KMH:.1f}", "km/h"),
        ("average speed", f"{lap.average_speed * MS_TO_KMH:.1f}", "km/h"),
        ("track length", f"{track.length:.1f}", "m"),
        ("segments", f"{track.n_segments}", f"of {track.step:.4f} m"),
    ]
    rows += [(f"sector {i}", f"{t:.3f}", "s") for i, t in enumerate(lap.sector_times, start=1)]
    rows += [
        ("traction zones", f"{summary['traction_zones']}", ""),
        ("braking zones", f"{summary['braking_zones']}", ""),
    ]
    if lap.has_kers:
        rows += _kers_rows(lap, summary)
    rows.append(("runtime", f"{lap.runtime * 1e3:.1f}", "ms"))
    if lap.compile_time >= 0.05:
        rows.append(("numba: compiling or loading kernels", f"{lap.compile_time:.1f}", "s"))
    for row in rows:
        table.add_row(*row)
    table.caption = ("wrote channels.csv, zones.csv, summary.json"
                     + (", " + ", ".join(f"{p}.png" for p in lap_plots(lap)) if plots else "")
                     + f" to {summary['output_dir']}")
    return table


def _kers_rows(lap, summary: dict) -> list[tuple[str, str, str]]:
    """The KERS rows of the lap table."""
    st = lap.setup
    rules = st.rules
    return [
        ("KERS", summary["kers"], st.layout.description),
        ("rules", rules.label, rules.description),
        ("plan", summary["plan"], ""),
        ("KERS released", f"{summary['kers_released_kj']:.1f}",
         "kJ out of the store" if rules.release_point == "store" else "kJ at the wheels"),
        ("KERS recovered", f"{summary['kers_recovered_kj']:.1f}",
         "kJ into the store" if rules.recovery_point == "store" else "kJ at the wheels"),
        ("lap time, KERS off", format_lap_time(summary["lap_time_no_kers_s"]),
         "m:ss.sss (same car and mass)"),
        ("KERS gain", f"{summary['kers_gain_s']:+.3f}", "s vs KERS off"),
        ("lap time, no KERS hardware", format_lap_time(summary["lap_time_without_kers_hardware_s"]),
         "m:ss.sss"),
        ("net gain", f"{summary['net_gain_s']:+.3f}", "s vs no KERS hardware"),
        ("fuel used, KERS off", f"{summary['fuel_used_no_kers_kg']:.3f}", "kg"),
        ("state of charge", f"{summary['soc_start'] * 100:.1f} \u2192 {summary['soc_end'] * 100:.1f}",
         "% start \u2192 end" + (" (charge sustaining)" if summary["charge_sustaining"] else "")),
    ]


TELEMETRY_FILES = ("telemetry.csv", "telemetry.png")
"""The files of ``--compare-telemetry``."""


def sector_frame(lap):
    """The sector times of ``lap``: ``sector``, ``end_m``, ``time_s``."""
    import pandas as pd

    return pd.DataFrame({"sector": range(1, len(lap.sector_times) + 1),
                         "end_m": lap.track.sector_ends, "time_s": lap.sector_times})


def lap_plots(lap) -> tuple[str, ...]:
    """Names of the plots written for ``lap`` (the KERS plots only with a KERS fitted)."""
    if not lap.has_kers:
        return LAP_PLOTS
    r = lap.setup.rules
    power_unit = (getattr(r, "fuel_mass_flow_limit", None) is not None
                  or getattr(r, "fuel_energy_flow_limit", None) is not None)
    return LAP_PLOTS + KERS_PLOTS + (POWER_UNIT_PLOTS if power_unit else ())


def write_lap_outputs(lap, folder: Path, summary: dict, plots: bool) -> None:
    """Write the CSV tables, ``summary.json`` and (optionally) the plots into ``folder``."""
    write_csv(lap.to_frame(), folder / "channels.csv")
    write_csv(lap.zone_frame(), folder / "zones.csv")
    write_json(folder / "summary.json", summary)
    if plots:
        from .. import plotting

        for name in lap_plots(lap):
            fig = getattr(plotting, f"plot_{name}")(lap)
            plotting.save(fig, folder / f"{name}.png")
            log.debug("plotted %s.png", name)


def _lap_arguments(parser: argparse.ArgumentParser) -> None:
    add_car_track_arguments(parser)
    parser.add_argument("--standing-start", action="store_true",
                        help="start the lap from rest instead of a flying lap")
    add_kers_arguments(parser, plan=True, optional=True)
    add_output_arguments(parser, DEFAULT_LAP_OUT)
    add_report_argument(parser)
    parser.add_argument("--compare-telemetry", default=None, metavar="FILE",
                        help="overlay a measured lap: a CSV of distance and speed (and "
                             "optionally throttle, brake, gear), with Fast-F1's column names "
                             "(Distance, Speed, nGear, Throttle, Brake) or channels.csv's; "
                             "writes telemetry.csv, telemetry.png and the RMS and largest "
                             "speed difference")
    parser.add_argument("--telemetry-offset", type=number, default=None, metavar="M",
                        help="search a shift of the telemetry along the lap of up to this "
                             "many metres for the smallest RMS speed difference (default "
                             "none: aligned at the line)")


@subcommand("lap", "simulate one lap and write channels, zones, summary and plots",
            _lap_arguments, settings=("car", "kers", "rules"))
def cmd_lap(args: argparse.Namespace) -> int:
    """Simulate one lap of a car on a track.

    Writes into --out: channels.csv (one row per segment, SI columns with the
    unit in the name plus speed_kmh and engine_speed_rpm), zones.csv (traction
    and braking zones, numbered as the plans and lto number them), summary.json,
    and the plots speed.png, track_map.png, gear_rpm.png, fuel_map.png and
    braking_split.png (unless --no-plots).
    Fuel volume uses a density of 0.75 kg/L (FIA fuel: 720-775 kg/m3).

    With --kers the car carries the KERS (its mass and inertia) and deploys it
    by --plan under --rules; the summary adds the energy released and
    recovered, the lap with the KERS switched off and the gain; channels.csv
    adds kers_force_n, kers_power_w, store_energy_j and state_of_charge;
    speed.png shows the lap with the KERS off and marks the deployment, and
    state_of_charge.png shows the store and the KERS power along the lap.
    """
    target = Path(args.out)
    check_output_target(target, LAP_FILES + TELEMETRY_FILES)
    layout, rules = load_kers_options(args)
    car, track = load_car_and_track(args)
    if layout is None:
        lap = simulate_lap(car, track, standing_start=args.standing_start, kers=False)
    else:
        lap = simulate_lap(car, track, standing_start=args.standing_start, kers=layout,
                           rules=rules, plan=args.plan if args.plan is not None else DEFAULT_PLAN,
                           initial_soc=args.initial_soc)
    log.info("lap %s in %.1f ms", format_lap_time(lap.lap_time), lap.runtime * 1e3)
    warn_implausible(lap.implausible)
    summary = lap_summary(lap, target)
    summary["settings_changed"] = settings_record(args)
    plots = not args.no_plots
    telemetry = None
    if args.telemetry_offset is not None:
        ranged_option(args.telemetry_offset, "telemetry-offset")
    if args.compare_telemetry is not None:
        from ..telemetry import compare_telemetry, read_telemetry

        telemetry = compare_telemetry(lap, read_telemetry(args.compare_telemetry),
                                      offset_search=args.telemetry_offset)
        summary["telemetry"] = telemetry.summary()
    elif args.telemetry_offset is not None:
        raise input_error(ConfigError, "option --telemetry-offset", "telemetry_offset",
                          args.telemetry_offset, "needs --compare-telemetry FILE")
    t0 = time.perf_counter()
    with staged_output(target, owned=LAP_FILES + TELEMETRY_FILES) as folder:
        write_lap_outputs(lap, folder, summary, plots or args.report)
        figures = {f"{p}.png": folder / f"{p}.png" for p in lap_plots(lap)}
        if telemetry is not None:
            from .. import plotting

            write_csv(telemetry.to_frame(), folder / "telemetry.csv")
            if plots or args.report:
                plotting.save(plotting.plot_telemetry(telemetry), folder / "telemetry.png")
                figures["telemetry.png"] = folder / "telemetry.png"
        if args.report:
            from ..report import lap_report

            report = lap_report(lap, summary, figures, {
                "sectors": sector_frame(lap), "zones": lap.zone_frame()})
            if telemetry is not None:
                report.section("Telemetry").quantities(telemetry.rows())
            report.write(folder / "report.html")
        drop_unkept_plots(folder, figures, plots)
    log.info("wrote %s in %.2f s", target, time.perf_counter() - t0)
    if args.json:
        emit_json(summary)
    else:
        rich_console().print(_lap_table(lap, summary, plots))
    return EXIT_OK
