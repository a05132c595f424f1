"""The ``hybridlap`` command-line tool.

Usage::

    hybridlap [-v] [--version] <command> [options]

    hybridlap lap [--car C] [--track T] [--step S] [--standing-start] [--out DIR]
                  [--json] [--no-plots] [--smoothing M] [--bridges N]
    hybridlap tracks
    hybridlap cars

Subcommands live in a registry: each is a small function decorated with
:func:`subcommand`, which also names the function that adds its options.
Options shared by several commands (car and track selection, output folder)
come from reusable ``add_*_arguments`` helpers, and every command that writes
files does so through :func:`staged_output`.

Error policy (see :mod:`hybridlap.exceptions`)
----------------------------------------------
* A :class:`~hybridlap.HybridlapError` prints one line
  ``hybridlap: error: <message>`` on stderr and exits with status 2. Nothing
  is left behind: outputs are written to a temporary folder next to the target
  and moved into place only when everything has succeeded, so an existing
  output folder is untouched by a failed run.
* Usage errors (unknown command or option, unparsable number) are argparse's
  and also exit with status 2.
* Any other exception is a bug and keeps its traceback.

``--json`` prints exactly one JSON object on stdout and nothing else; the
files are still written to ``--out``. Log messages (``-v``: info, ``-vv``:
debug) go to stderr.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import shutil
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from . import __version__, list_cars, list_tracks, load_car, load_track, simulate_lap
from .exceptions import ConfigError, HybridlapError, input_error
from .vehicle import RPM

__all__ = ["main", "build_parser", "subcommand", "SUBCOMMANDS", "staged_output",
           "FUEL_DENSITY_KG_PER_L", "channels_frame", "zones_frame"]

log = logging.getLogger("hybridlap")

PROG = "hybridlap"
EXIT_OK = 0
EXIT_ERROR = 2

FUEL_DENSITY_KG_PER_L = 0.75
"""Fuel density used to convert fuel mass to volume [kg/L].

The FIA fuel specification for Formula 1 petrol allows a density of
720-775 kg/m³ (at 15 °C); 0.75 kg/L is mid-range.
"""

MS_TO_KMH = 3.6

DEFAULT_CAR = "f1-2009"
DEFAULT_TRACK = "hybridlap-park"
DEFAULT_STEP = 1.0
DEFAULT_LAP_OUT = Path("hybridlap-out") / "lap"

LAP_PLOTS = ("speed", "track_map", "gear_rpm", "fuel_map")
LAP_FILES = ("channels.csv", "zones.csv", "summary.json") + tuple(f"{p}.png" for p in LAP_PLOTS)
"""Every file that ``hybridlap lap`` owns in its output folder."""


# =========================================================================== registry

@dataclass(frozen=True)
class Subcommand:
    """One ``hybridlap <name>`` command."""

    name: str
    help: str
    run: Callable[[argparse.Namespace], int]
    arguments: Callable[[argparse.ArgumentParser], None]


SUBCOMMANDS: dict[str, Subcommand] = {}
"""Registered subcommands by name, in registration order."""


def subcommand(name: str, help: str,
               arguments: Callable[[argparse.ArgumentParser], None] | None = None):
    """Register the decorated ``run(args) -> int`` as ``hybridlap <name>``.

    Parameters
    ----------
    name : str
        Command name.
    help : str
        One-line help; the function's docstring becomes the long description.
    arguments : callable, optional
        ``arguments(parser)`` adds the command's options.
    """
    def register(run: Callable[[argparse.Namespace], int]):
        if name in SUBCOMMANDS:
            raise ValueError(f"subcommand {name!r} registered twice")
        SUBCOMMANDS[name] = Subcommand(name, help, run, arguments or (lambda _parser: None))
        return run
    return register


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Lap-time, energy and race-strategy simulation of Formula 1 cars with "
                    "KERS (after SAE 2008-01-2964).")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="log progress to stderr (-v info, -vv debug)")
    subparsers = parser.add_subparsers(dest="command", metavar="<command>", required=True)
    for cmd in SUBCOMMANDS.values():
        sub = subparsers.add_parser(cmd.name, help=cmd.help, description=_doc(cmd.run) or cmd.help,
                                    formatter_class=argparse.RawDescriptionHelpFormatter)
        cmd.arguments(sub)
        sub.set_defaults(_run=cmd.run)
    return parser


def _doc(func: Callable) -> str:
    text = (func.__doc__ or "").strip()
    return "\n".join(line.strip() for line in text.splitlines())


def main(argv: list[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version and usage errors
        return exc.code if isinstance(exc.code, int) else EXIT_ERROR
    handler = _setup_logging(args.verbose)
    try:
        return args._run(args)
    except HybridlapError as exc:
        message = " ".join(str(exc).split()) or type(exc).__name__
        print(f"{PROG}: error: {message}", file=sys.stderr)
        return EXIT_ERROR
    finally:
        _teardown_logging(handler)


# =========================================================================== shared helpers

def _setup_logging(verbose: int) -> logging.Handler | None:
    """Send the ``hybridlap`` logger to a rich handler on stderr when verbose."""
    if verbose <= 0:
        return None
    from rich.console import Console
    from rich.logging import RichHandler

    handler = RichHandler(console=Console(stderr=True), show_time=False, show_path=False,
                          markup=False, rich_tracebacks=False)
    handler.setFormatter(logging.Formatter("%(message)s"))
    handler._hybridlap_previous_level = log.level  # type: ignore[attr-defined]
    log.addHandler(handler)
    log.setLevel(logging.INFO if verbose == 1 else logging.DEBUG)
    return handler


def _teardown_logging(handler: logging.Handler | None) -> None:
    if handler is None:
        return
    log.removeHandler(handler)
    log.setLevel(getattr(handler, "_hybridlap_previous_level", logging.NOTSET))


def _console(stderr: bool = False):
    from rich.console import Console

    return Console(stderr=stderr, highlight=False)


def emit_json(obj: dict) -> None:
    """Print ``obj`` as one JSON document on stdout (NaN is a bug, not valid JSON)."""
    sys.stdout.write(json.dumps(obj, indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()


def format_lap_time(seconds: float) -> str:
    """A duration as ``m:ss.sss``."""
    millis = int(round(float(seconds) * 1000.0))
    minutes, millis = divmod(millis, 60_000)
    return f"{minutes}:{millis / 1000.0:06.3f}"


def positive_option(value: float, option: str) -> float:
    """``value`` if it is a finite number > 0, else a ConfigError naming ``--option``."""
    if not (math.isfinite(value) and value > 0.0):
        raise input_error(ConfigError, f"option --{option}", option, value,
                          "must be a finite number > 0")
    return float(value)


def non_negative_option(value: float, option: str) -> float:
    """``value`` if it is a finite number >= 0, else a ConfigError naming ``--option``."""
    if not (math.isfinite(value) and value >= 0.0):
        raise input_error(ConfigError, f"option --{option}", option, value,
                          "must be a finite number >= 0")
    return value


def add_car_track_arguments(parser: argparse.ArgumentParser) -> None:
    """``--car``, ``--track``, ``--step``, ``--smoothing`` and ``--bridges``."""
    group = parser.add_argument_group("car and track")
    group.add_argument("--car", default=DEFAULT_CAR, metavar="C",
                       help=f"built-in car name or car TOML file (default {DEFAULT_CAR}; "
                            "see 'hybridlap cars')")
    group.add_argument("--track", default=DEFAULT_TRACK, metavar="T",
                       help=f"built-in track name, racetrack-database CSV or track TOML file "
                            f"(default {DEFAULT_TRACK}; see 'hybridlap tracks')")
    group.add_argument("--step", type=float, default=DEFAULT_STEP, metavar="S",
                       help=f"segment length [m] (default {DEFAULT_STEP:g})")
    group.add_argument("--smoothing", type=float, default=None, metavar="M",
                       help="RMS tolerance of the CSV centreline spline fit [m] "
                            "(default 0.2 centrelines, 0.1 racing lines; ignored for TOML)")
    group.add_argument("--bridges", type=int, default=0, metavar="N",
                       help="number of places where the circuit crosses itself on a bridge "
                            "(default 0)")


def add_output_arguments(parser: argparse.ArgumentParser, default: Path) -> None:
    """``--out``, ``--json`` and ``--no-plots``."""
    group = parser.add_argument_group("output")
    group.add_argument("--out", type=Path, default=default, metavar="DIR",
                       help=f"output folder (default {default.as_posix()}, relative to the "
                            "current folder); its files are replaced only if the run succeeds")
    group.add_argument("--json", action="store_true",
                       help="print the summary as one JSON object on stdout, nothing else")
    group.add_argument("--no-plots", action="store_true", help="skip the PNG plots")


def load_car_and_track(args: argparse.Namespace):
    """Validate the shared options and load ``(car, track)``."""
    step = positive_option(args.step, "step")
    if args.smoothing is not None:
        non_negative_option(args.smoothing, "smoothing")
    if args.bridges < 0:
        raise input_error(ConfigError, "option --bridges", "bridges", args.bridges,
                          "must be an integer >= 0")
    car = load_car(args.car)
    log.info("car %s (%s)", car.name, car.source or args.car)
    track = load_track(args.track, step=step, smoothing=args.smoothing, bridges=args.bridges)
    log.info("track %s (%s): %.1f m, %d segments of %.4f m", track.name, track.source,
             track.length, track.n_segments, track.step)
    return car, track


def _check_output_target(target: Path) -> None:
    if target.exists() and not target.is_dir():
        raise input_error(ConfigError, "option --out", "out", str(target),
                          "exists and is not a folder")


@contextmanager
def staged_output(target: str | os.PathLike, owned: Iterable[str] = ()) -> Iterator[Path]:
    """Write a command's outputs all-or-nothing.

    Yields a fresh temporary folder next to ``target`` (same file system).
    When the block succeeds its files replace those of ``target`` (created if
    needed); the files named in ``owned`` that the block did not write this
    time are removed from ``target`` so that no stale output stays behind.
    Other files in ``target`` are kept. When the block raises, the temporary
    folder and any parent folders created for it are removed and ``target``
    is left as it was.
    """
    target = Path(target)
    _check_output_target(target)
    missing = []
    parent = target.parent.absolute()
    while not parent.exists():
        missing.append(parent)
        parent = parent.parent
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it private; the result is a normal folder
        yield tmp
        if not target.exists():
            os.replace(tmp, target)
        else:
            written = {p.name for p in tmp.iterdir()}
            for name in sorted(written):
                dest = target / name
                if dest.is_dir() and not dest.is_symlink():
                    shutil.rmtree(dest)
                os.replace(tmp / name, dest)
            for name in set(owned) - written:
                stale = target / name
                if stale.is_file() or stale.is_symlink():
                    stale.unlink()
            tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        for folder in missing:  # deepest first; only the ones this call created, if empty
            try:
                folder.rmdir()
            except OSError:
                break
        raise


# =========================================================================== lap tables

_CHANNEL_COLUMNS = {
    "distance": "distance_m",
    "time": "time_s",
    "dt": "dt_s",
    "speed": "speed_mps",
    "speed_kmh": "speed_kmh",
    "longitudinal_acceleration": "longitudinal_acceleration_mps2",
    "lateral_acceleration": "lateral_acceleration_mps2",
    "curvature": "curvature_1pm",
    "gear": "gear",
    "engine_speed": "engine_speed_radps",
    "engine_speed_rpm": "engine_speed_rpm",
    "engine_torque": "engine_torque_nm",
    "throttle": "throttle",
    "engine_power": "engine_power_w",
    "tractive_force": "tractive_force_n",
    "brake_force": "brake_force_n",
    "brake_power": "brake_power_w",
    "resistance_force": "resistance_force_n",
    "cornering_limit": "cornering_limit_mps",
    "mode": "mode",
    "fuel_mass_flow": "fuel_mass_flow_kgps",
    "fuel_used": "fuel_used_kg",
    "engine_brake_force": "engine_brake_force_n",
    "friction_brake_front": "friction_brake_front_n",
    "friction_brake_rear": "friction_brake_rear_n",
    "brake_pressure_front": "brake_pressure_front_pa",
    "brake_pressure_rear": "brake_pressure_rear_pa",
    "rear_axle_capacity": "rear_axle_capacity_n",
    "kers_force": "kers_force_n",
    "kers_power": "kers_power_w",
    "store_energy": "store_energy_j",
    "state_of_charge": "state_of_charge",
}
"""Channel -> CSV column with its unit (``_1pm`` is 1/m; ``mode`` -1 braking, 0 coast,
1 traction). Channels not listed keep their name."""


def channels_frame(lap):
    """The lap channels for ``channels.csv``: unit-suffixed columns, plus km/h and rpm.

    One row per segment, values at the segment start, plus ``dt_s``, the time
    spent on the segment, so that ``time_s + dt_s`` of the last row is the lap
    time.
    """
    ch = lap.channels.copy()
    if "speed" in ch.columns:
        ch.insert(ch.columns.get_loc("speed") + 1, "speed_kmh", ch["speed"] * MS_TO_KMH)
    if "engine_speed" in ch.columns:
        ch.insert(ch.columns.get_loc("engine_speed") + 1, "engine_speed_rpm",
                  ch["engine_speed"] / RPM)
    return ch.rename(columns=_CHANNEL_COLUMNS)


_ZONE_COLUMNS = {
    "start_distance": "start_distance_m",
    "end_distance": "end_distance_m",
    "length": "length_m",
    "entry_speed": "entry_speed_mps",
    "exit_speed": "exit_speed_mps",
}


def zones_frame(lap):
    """The traction/braking zones for ``zones.csv``, unit-suffixed, speeds also in km/h."""
    z = lap.zones.copy()
    for col in ("entry_speed", "exit_speed"):
        if col in z.columns:
            z.insert(z.columns.get_loc(col) + 1, f"{col}_kmh", z[col] * MS_TO_KMH)
    return z.rename(columns=_ZONE_COLUMNS)


def lap_summary(lap, output_dir: Path) -> dict:
    """``lap.summary()`` plus fuel volume, solver runtime and output folder."""
    summary = dict(lap.summary())
    summary["fuel_used_l"] = round(lap.fuel_used / FUEL_DENSITY_KG_PER_L, 5)
    summary["runtime_s"] = round(float(lap.runtime), 6)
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
         f"L (at {FUEL_DENSITY_KG_PER_L:g} kg/L)"),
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
        ("runtime", f"{lap.runtime * 1e3:.1f}", "ms"),
    ]
    for row in rows:
        table.add_row(*row)
    table.caption = ("wrote channels.csv, zones.csv, summary.json"
                     + (", " + ", ".join(f"{p}.png" for p in LAP_PLOTS) if plots else "")
                     + f" to {summary['output_dir']}")
    return table


def write_lap_outputs(lap, folder: Path, summary: dict, plots: bool) -> None:
    """Write the CSV tables, ``summary.json`` and (optionally) the plots into ``folder``."""
    channels_frame(lap).to_csv(folder / "channels.csv", index=False)
    zones_frame(lap).to_csv(folder / "zones.csv", index=False)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n",
                                         encoding="utf-8")
    if plots:
        from . import plotting

        for name in LAP_PLOTS:
            fig = getattr(plotting, f"plot_{name}")(lap)
            plotting.save(fig, folder / f"{name}.png")
            log.debug("plotted %s.png", name)


# =========================================================================== subcommands

def _lap_arguments(parser: argparse.ArgumentParser) -> None:
    add_car_track_arguments(parser)
    parser.add_argument("--standing-start", action="store_true",
                        help="start the lap from rest instead of a flying lap")
    add_output_arguments(parser, DEFAULT_LAP_OUT)


@subcommand("lap", "simulate one lap and write channels, zones, summary and plots",
            _lap_arguments)
def cmd_lap(args: argparse.Namespace) -> int:
    """Simulate one lap of a car on a track.

    Writes into --out: channels.csv (one row per segment, SI columns with the
    unit in the name plus speed_kmh and engine_speed_rpm), zones.csv (traction
    and braking zones), summary.json, and the plots speed.png, track_map.png,
    gear_rpm.png and fuel_map.png (unless --no-plots). Fuel volume uses a
    density of 0.75 kg/L (FIA fuel: 720-775 kg/m3).
    """
    target = Path(args.out)
    _check_output_target(target)
    car, track = load_car_and_track(args)
    lap = simulate_lap(car, track, standing_start=args.standing_start)
    log.info("lap %s in %.1f ms", format_lap_time(lap.lap_time), lap.runtime * 1e3)
    summary = lap_summary(lap, target)
    plots = not args.no_plots
    t0 = time.perf_counter()
    with staged_output(target, owned=LAP_FILES) as folder:
        write_lap_outputs(lap, folder, summary, plots)
    log.info("wrote %s in %.2f s", target, time.perf_counter() - t0)
    if args.json:
        emit_json(summary)
    else:
        _console().print(_lap_table(lap, summary, plots))
    return EXIT_OK


def _builtin_track_description(name: str) -> str:
    """The ``description`` of a built-in track's TOML file ("" if none)."""
    try:
        text = resources.files("hybridlap.track.data").joinpath(f"{name}.toml").read_text(
            encoding="utf-8")
        return str(tomllib.loads(text).get("description", ""))
    except (OSError, tomllib.TOMLDecodeError):
        return ""


@subcommand("tracks", "list the built-in tracks")
def cmd_tracks(args: argparse.Namespace) -> int:
    """List the built-in tracks.

    Any racetrack-database CSV file (x_m, y_m[, w_tr_right_m, w_tr_left_m]) or
    hybridlap track TOML file can also be given to --track by its path.
    """
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="built-in tracks", header_style="bold")
    table.add_column("name", no_wrap=True)
    table.add_column("title")
    table.add_column(escape("length [km]"), justify="right")
    table.add_column("sectors", justify="right")
    table.add_column("description")
    for name in list_tracks():
        track = load_track(name)
        table.add_row(name, track.name, f"{track.length / 1000.0:.3f}",
                      str(len(track.sector_ends)), _builtin_track_description(name))
    console = _console()
    console.print(table)
    console.print("Any racetrack-database CSV file or hybridlap track TOML file also works: "
                  "--track path/to/track.csv")
    return EXIT_OK


def peak_power(car) -> tuple[float, float]:
    """Peak full-load power max(T ω) up to the rev limit [W] and its engine speed [rpm]."""
    rpm = np.linspace(0.0, car.engine.rev_limit_rpm, 2001)
    torque = np.interp(rpm, car.engine.speed_rpm, car.engine.full_load_torque_nm)
    power = torque * rpm * RPM
    i = int(np.argmax(power))
    return float(power[i]), float(rpm[i])


@subcommand("cars", "list the built-in cars")
def cmd_cars(args: argparse.Namespace) -> int:
    """List the built-in cars.

    A car TOML file (see the f1-2009 preset for a commented example) can also
    be given to --car by its path.
    """
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="built-in cars", header_style="bold")
    table.add_column("name", no_wrap=True)
    table.add_column(escape("mass [kg]"), justify="right")
    table.add_column(escape("peak power [kW]"), justify="right")
    table.add_column("gears", justify="right")
    table.add_column("description")
    for name in list_cars():
        car = load_car(name)
        power, at_rpm = peak_power(car)
        table.add_row(name, f"{car.total_mass:.0f}", f"{power / 1000.0:.0f} @ {at_rpm:,.0f} rpm",
                      str(len(car.gearbox.ratios)), car.description)
    console = _console()
    console.print(table)
    console.print("mass: car with driver and its fuel load. Any car TOML file also works: "
                  "--car path/to/car.toml")
    return EXIT_OK


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
