"""The malformed-input classes of issue 14, run through the command line, with counts.

Issue 14 tried 527 malformed inputs "across every file kind and option" and
listed what broke. This script rebuilds those classes from the issue's list and
runs every case through ``hybridlap`` (``tests/cli_harness.py``: a forked child
per case, a 60 s bound), then prints, per class, how many cases gave a valid
result (``ok``), a one-line exit-2 error (``error``) or broke the error policy
(``traceback``, ``hang``, ``accepted``: an invalid input run with exit 0,
``nan-output``, ``multi-line``)::

    python benchmarks/malformed.py                  # every class
    python benchmarks/malformed.py --classes car-file,options
    python benchmarks/malformed.py --list           # the cases, not run
    PYTHONPATH=/path/to/other/src python benchmarks/malformed.py   # another version

The classes:

* ``car-file``, ``kers-file``, ``rules-file``, ``race-settings``, ``track-toml``:
  the built-in file with one number (or one element of a list) replaced by
  NaN, inf, -inf, the number as text, a million times it, 0, its negative or a
  millionth of it. NaN, inf, text and a million times must be refused; the
  others may run or be refused, but never break the policy.
* ``track-csv``, ``plan``, ``telemetry``: CSV files and plan strings with text,
  NaN, inf, Python-only number spellings (``-3_203.116``), too few rows,
  duplicates, wrong columns, empty files, binary bytes.
* ``options``: every numeric option of lap, fco, lto, race and study with
  ``abc``, NaN, inf, -inf, -1, 0, 1e-9, 1e9 and 2.5.
* ``set``: ``--set`` with NaN, inf, text, bare words, lists and absurd values.
* ``out``: ``--out`` under a file, on a read-only file system, a 300-character
  name, a dangling symlink, a full disk, a user folder named like an output
  file, the empty string.
* ``argparse``: unknown commands and options, values that do not parse.
* ``raw-bytes``: seeded random bytes as every file kind.
* ``issue``: every other input the issue names (bank 180°, a 10^9 m circle,
  ``--step 1e-9``, a 1 km circle, 10x downforce, a 1 kg car...).
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from importlib import resources
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from cli_harness import (Case, dotted, dump_toml, numeric_leaves, print_summary,  # noqa: E402
                         run_case, with_value)
from hybridlap.validation import RANGES  # noqa: E402

DATABASE = ROOT.parent / "shared" / "data" / "racetrack-database"
FAST = ["--step", "5", "--no-plots"]
TRACK = ["--track", "oval"]


def preset(package: str, name: str) -> dict:
    return tomllib.loads(resources.files(package).joinpath(f"{name}.toml").read_text("utf-8"))


def mutations(value):
    """(label, new value, must fail) for one number or list of numbers."""
    if isinstance(value, list):
        first = value[0]
        if isinstance(first, list):           # a table: mutate its first cell
            return [(label, [[v] + first[1:]] + value[1:], fail)
                    for label, v, fail in mutations(first[0])[:3]]
        return [("nan element", [float("nan")] + value[1:], True),
                ("inf element", [float("inf")] + value[1:], True),
                ("text element", [str(first)] + value[1:], True)]
    huge = value * 1e6 if value else 1e9
    return [("nan", float("nan"), True), ("inf", float("inf"), True),
            ("-inf", float("-inf"), True), ("text", str(value), True),
            ("x1e6", huge, True), ("zero", 0 * value, False),
            ("negative", -value if value else -1.0, False),
            ("x1e-6", value * 1e-6 if value else 1e-9, False)]


NO_LIMIT = {name for name, rng in RANGES["Rules"].items() if rng.infinite}
"""The rules' top-level fields whose inf means "no limit" (hybridlap.validation): inf is a
valid value there."""


def file_cases(klass: str, data: dict, filename: str, argv: list[str],
               skip=()) -> list[Case]:
    cases = []
    for path, value in numeric_leaves(data):
        if dotted(path) in skip:
            continue
        for label, new, fail in mutations(value):
            if label == "inf" and len(path) == 1 and path[0] in NO_LIMIT:
                fail = False
            text = dump_toml(with_value(data, path, new))
            cases.append(Case(klass, f"{dotted(path)} = {label}", argv, {filename: text},
                              must_fail=fail))
    return cases


def car_cases() -> list[Case]:
    car = preset("hybridlap.vehicle.presets", "f1-2009")
    return file_cases("car-file", car, "car.toml",
                      ["lap", "--car", "{dir}/car.toml", *TRACK, *FAST, "--kers", "none"])


def kers_cases() -> list[Case]:
    out = []
    for name in ("E2", "M1"):
        data = preset("hybridlap.kers.presets.layouts", name)
        for c in file_cases("kers-file", data, "kers.toml",
                            ["lap", "--kers", "{dir}/kers.toml", *TRACK, *FAST]):
            c.name = f"{name}: {c.name}"
            out.append(c)
    return out


def rules_cases() -> list[Case]:
    out = []
    for name in ("fia-2009", "fia-2014"):
        data = preset("hybridlap.kers.presets.rules", name)
        for c in file_cases("rules-file", data, "rules.toml",
                            ["lap", "--rules", "{dir}/rules.toml", *TRACK, *FAST]):
            c.name = f"{name}: {c.name}"
            out.append(c)
    return out


RACE_SETTINGS = {
    "laps": 12, "tank_kg": 110.0, "min_fuel_kg": 1.0, "refuel_rate_l_s": 12.1,
    "fuel_density_kg_l": 0.75, "tyre_change_s": 4.0, "stop_allowance_s": 1.0,
    "pit_speed_kmh": 100.0, "pit_model": "exact", "two_compounds": True,
    "compounds": [{"name": "soft", "degradation_s_per_lap": 0.06, "max_laps": 25},
                  {"name": "hard", "offset_s": 0.5, "degradation_s_per_lap": 0.02}],
}
RACE = ["race", *TRACK, *FAST, "--method", "exact", "--strategy", "none", "--stops", "2"]


def race_cases() -> list[Case]:
    cases = file_cases("race-settings", RACE_SETTINGS, "race.toml",
                       RACE + ["--settings", "{dir}/race.toml"])
    for key, value in (("laps", "12"), ("two_compounds", "yes"), ("pit_model", 3),
                       ("laps", 12.5), ("compounds", "soft")):
        data = dict(RACE_SETTINGS, **{key: value})
        cases.append(Case("race-settings", f"{key} = {value!r}", RACE + ["--settings",
                          "{dir}/race.toml"], {"race.toml": dump_toml(data)}))
    return cases


def track_toml() -> dict:
    data = preset("hybridlap.track.data", "oval")
    for piece in data["segment"]:
        piece.setdefault("gradient_pct", 0.0)
        piece.setdefault("bank_deg", 0.0)
    return data


def track_toml_cases() -> list[Case]:
    data = track_toml()
    return file_cases("track-toml", data, "track.toml",
                      ["lap", "--track", "{dir}/track.toml", *FAST, "--kers", "none"])


def ellipse(rows: int = 200, columns: int = 4) -> list[str]:
    import math

    out = []
    for k in range(rows):
        a = 2 * math.pi * k / rows
        cells = [f"{600 * math.cos(a):.3f}", f"{350 * math.sin(a):.3f}"]
        if columns == 4:
            cells += ["6.0", "6.0"]
        out.append(",".join(cells))
    return out


def csv_text(rows: list[str], header: str = "# x_m,y_m,w_tr_right_m,w_tr_left_m") -> str:
    return header + "\n" + "\n".join(rows) + "\n"


def track_csv_cases() -> list[Case]:
    argv = ["lap", "--track", "{dir}/track.csv", *FAST, "--kers", "none"]
    base = ellipse()
    variants = {}
    for cell in ("abc", "nan", "inf", "-inf", "-3_203.116", "1e400", "0x10", "1,5", "", " ",
                 "1e12", "--3"):
        rows = list(base)
        parts = rows[37].split(",")
        parts[0] = cell
        rows[37] = ",".join(parts)
        variants[f"x cell {cell!r}"] = (csv_text(rows), True)
        rows = list(base)
        parts = rows[50].split(",")
        parts[2] = cell
        rows[50] = ",".join(parts)
        variants[f"width cell {cell!r}"] = (csv_text(rows), cell not in ("1e12",))
    rows = list(base)
    rows[10] = rows[9]
    variants["duplicate point"] = (csv_text(rows), True)
    variants["five points"] = (csv_text(base[::40]), True)
    variants["three columns"] = (csv_text([",".join(r.split(",")[:3]) for r in base]), True)
    variants["negative width"] = (csv_text([r.rsplit(",", 1)[0] + ",-2.0" for r in base]), True)
    variants["empty file"] = ("", True)
    variants["header only"] = ("# x_m,y_m,w_tr_right_m,w_tr_left_m\n", True)
    variants["bom"] = ("\ufeff" + csv_text(base), False)
    variants["binary"] = (bytes(range(256)) * 4, True)
    variants["latin-1"] = ("# é\n".encode("latin-1") + csv_text(base).encode(), True)
    variants["figure eight"] = (csv_text([f"{600 * __import__('math').sin(2 * t / 200 * 6.2832):.3f},"
                                          f"{350 * __import__('math').sin(t / 200 * 6.2832):.3f}"
                                          for t in range(200)], "# x_m,y_m"), False)
    variants["huge circle"] = (csv_text([",".join(f"{float(c) * 1e6:.1f}" for c in r.split(",")[:2])
                                         for r in base], "# x_m,y_m"), True)
    variants["tiny circle"] = (csv_text([",".join(f"{float(c) * 1e-3:.6f}"
                                                  for c in r.split(",")[:2])
                                         for r in base], "# x_m,y_m"), False)
    variants["racing line"] = (csv_text([",".join(r.split(",")[:2]) for r in base], "# x_m,y_m"),
                               False)
    return [Case("track-csv", name, argv, {"track.csv": text}, must_fail=fail)
            for name, (text, fail) in variants.items()]


def plan_cases() -> list[Case]:
    argv = ["lap", *TRACK, *FAST, "--plan"]
    cases = []
    for plan in ("shares:3=nan", "shares:", "longest:0", "longest:-3", "longest:x", "zones:",
                 "zones:0", "zones:99", "zones:1,1", "shares:1=inf", "shares:1=-0.5",
                 "shares:1=0.6,2=0.6", "shares:1=1e400", "shares:1", "longest:1e9",
                 "longest:3.5", "everywhere:1", "nothing", "", " ", "shares:1=0.5,1=0.5",
                 "longest:99999999999999999999"):
        # longest:N with more zones than the lap has takes them all (a valid plan)
        cases.append(Case("plan", f"--plan {plan!r}", argv + [plan],
                          must_fail=plan not in ("longest:1e9", "longest:99999999999999999999")))
    for name, text in {
        "text power": "distance_m,power_kw\n0,abc\n500,60\n",
        "nan power": "distance_m,power_kw\n0,nan\n500,60\n",
        "inf power": "distance_m,power_kw\n0,inf\n500,60\n",
        "negative power": "distance_m,power_kw\n0,-5\n500,60\n",
        "huge power": "distance_m,power_kw\n0,1e12\n500,60\n",
        "decreasing distance": "distance_m,power_kw\n500,60\n0,60\n",
        "missing column": "distance_m\n0\n500\n",
        "empty": "",
        "header only": "distance_m,power_kw\n",
        "underscore number": "distance_m,power_kw\n0,6_0\n500,60\n",
        "nan distance": "distance_m,power_kw\nnan,60\n500,60\n",
        "binary": bytes(range(200)),
    }.items():
        # < 0: a harvest request; inf: as much as the rules and the hardware allow (the
        # plan CSV's documented meaning, README "The power units")
        fail = name not in ("huge power", "negative power", "inf power")
        cases.append(Case("plan", f"CSV {name}", argv + ["{dir}/plan.csv"], {"plan.csv": text},
                          must_fail=fail))
    return cases


def telemetry_cases() -> list[Case]:
    argv = ["lap", *TRACK, *FAST, "--compare-telemetry", "{dir}/tel.csv"]
    good = "Distance,Speed\n" + "\n".join(f"{d},{200 + (d // 50) % 50}"
                                         for d in range(0, 2900, 50)) + "\n"
    assert "\n100,202\n" in good
    cases = []
    for name, text in {
        "text speed": good.replace("\n100,", "\n100,abc\n", 1).replace("abc\n", "abc,", 1),
        "nan speed": good.replace("\n100,202\n", "\n100,nan\n", 1),
        "inf speed": good.replace("\n100,202\n", "\n100,inf\n", 1),
        "negative speed": good.replace("\n100,202\n", "\n100,-250\n", 1),
        "huge speed": good.replace("\n100,202\n", "\n100,1e9\n", 1),
        "empty": "",
        "one row": "Distance,Speed\n0,100\n",
        "no speed column": "Distance,Throttle\n0,1\n100,1\n",
        "decreasing distance": "Distance,Speed\n100,200\n0,200\n",
        "binary": bytes(range(256)),
    }.items():
        cases.append(Case("telemetry", name, argv, {"tel.csv": text}))
    for offset in ("nan", "inf", "-5", "1e9", "abc"):
        cases.append(Case("telemetry", f"--telemetry-offset {offset}",
                          argv + ["--telemetry-offset", offset], {"tel.csv": good},
                          must_fail=offset != "1e9"))
    return cases


BAD_NUMBERS = ("abc", "nan", "inf", "-inf", "-1", "0", "1e-9", "1e9", "2.5")

OPTIONS = {
    "lap": (["lap", *TRACK, "--no-plots"], ["--step", "--smoothing", "--initial-soc",
                                             "--bridges"]),
    "fco": (["fco", *TRACK, *FAST], ["--energy-step", "--power-levels"]),
    "lto": (["lto", *TRACK, *FAST], ["--zones", "--energy-unit", "--workers"]),
    "lto exact": (["lto", *TRACK, *FAST, "--method", "exact"], ["--resolution"]),
    "race": (RACE, ["--laps", "--stops", "--tank", "--min-fuel", "--pit-speed"]),
    "race exact": (RACE, ["--reserve-step"]),
    "compare": (["compare", *TRACK, "--kers", "none", "--kers", "E2", *FAST],
                ["--mini-sectors"]),
    "study": (["study", "zones", *TRACK, *FAST], ["--step"]),
}
OK_VALUES = {("--initial-soc", "0"), ("--zones", "1e9"), ("--laps", "1e9")}


def option_cases() -> list[Case]:
    cases = []
    for label, (argv, options) in OPTIONS.items():
        for option in options:
            for value in BAD_NUMBERS:
                fail = value in ("abc", "nan", "inf", "-inf", "-1", "1e9", "1e-9")
                if option in ("--smoothing", "--initial-soc", "--bridges") and value == "0":
                    fail = False
                if option == "--initial-soc" and value in ("1e-9",):
                    fail = False
                if option in ("--step",) and value == "2.5":
                    fail = False
                if option in ("--smoothing",) and value in ("2.5", "1e-9"):
                    fail = False
                if option in ("--tank", "--pit-speed", "--energy-step", "--resolution",
                              "--reserve-step", "--telemetry-offset") and value == "2.5":
                    fail = False
                if option in ("--min-fuel",) and value in ("0", "2.5", "1e-9"):
                    fail = False
                if option in ("--stops", "--workers", "--zones", "--laps") and value == "2.5":
                    fail = True
                if option == "--reserve-step":
                    argv2 = [a for a in argv]
                else:
                    argv2 = argv
                cases.append(Case("options", f"{label} {option} {value}",
                                  argv2 + [option, value], must_fail=fail))
    return cases


SETS = {
    "geometry.cg_height_m": ["lap", *TRACK, *FAST, "--kers", "none"],
    "mass.car_with_driver_kg": ["lap", *TRACK, *FAST, "--kers", "none"],
    "tyre.mu_lateral": ["lap", *TRACK, *FAST, "--kers", "none"],
    "aero.drag_area_m2": ["lap", *TRACK, *FAST, "--kers", "none"],
    "motor.max_power_kw": ["lap", *TRACK, *FAST],
    "store.capacitance_f": ["lap", *TRACK, *FAST],
    "release_limit_kj": ["lap", *TRACK, *FAST],
    "laps": RACE,
    "tyre_change_s": RACE,
}


def set_cases() -> list[Case]:
    cases = []
    for key, argv in SETS.items():
        for value in ("nan", "inf", "-inf", '"605"', "abc", "[1,2]", "1e300", "-1", "true",
                      "{a=1}"):
            if key == "aero.drag_area_m2" and value == "[1,2]":
                continue
            cases.append(Case("set", f"--set {key}={value}", argv + ["--set", f"{key}={value}"]))
    for item in ("geometry.cg_heigth_m=0.28", "=3", "geometry.=1", "nosuch=1", "geometry=1",
                 "geometry.cg_height_m"):
        cases.append(Case("set", f"--set {item}", SETS["geometry.cg_height_m"] + ["--set", item]))
    return cases


def _mount(folder: Path, options: str) -> object:
    """Mount a tmpfs at ``folder`` (root only); return the clean-up."""
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(folder)],
                          capture_output=True)
    if done.returncode != 0:
        return None

    def cleanup():
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)
    return cleanup


def out_cases() -> list[Case]:
    lap = ["lap", *TRACK, *FAST, "--kers", "none", "--out"]

    def under_file(folder):
        (folder / "afile").write_text("x")

    def dangling(folder):
        os.symlink(folder / "nowhere", folder / "link")

    def user_folder(folder):
        (folder / "out" / "summary.json").mkdir(parents=True)
        (folder / "out" / "summary.json" / "precious.txt").write_text("keep me")

    def read_only(folder):
        return _mount(folder / "ro", "ro,size=1m")

    def full(folder):
        cleanup = _mount(folder / "full", "size=64k")
        if cleanup is not None:
            (folder / "full" / "filler").write_bytes(b"\0" * 60_000)
        return cleanup

    cases = [
        Case("out", "under a file", lap + ["{dir}/afile/out"], setup=under_file),
        Case("out", "dangling symlink", lap + ["{dir}/link"], setup=dangling),
        Case("out", "300-character name", lap + ["{dir}/" + "o" * 300]),
        Case("out", "user folder named summary.json", lap + ["{dir}/out"], setup=user_folder),
        Case("out", "empty string", lap + [""]),
        Case("out", "existing file", lap + ["{dir}/afile"], setup=under_file),
    ]
    if os.geteuid() == 0:
        cases += [Case("out", "read-only file system", lap + ["{dir}/ro/out"], setup=read_only),
                  Case("out", "full disk", lap + ["{dir}/full/out"], setup=full)]
    return cases


def argparse_cases() -> list[Case]:
    return [Case("argparse", " ".join(a), a) for a in (
        ["nosuchcommand"], ["lap", "--nosuchoption"], ["lap", "--step", "abc"],
        ["race", "--laps", "x"], ["fco", "--power-levels", "2.5"], ["lap", "--step"],
        [], ["study"], ["study", "nosuchstudy"], ["lap", "--kers"], ["lto", "--zones", "x"],
        ["race", "--stops", "1.5"], ["--nosuchglobal"], ["lap", "extra", "positional"])]


def raw_bytes_cases(seed: int = 14) -> list[Case]:
    rng = random.Random(seed)
    targets = {
        "car.toml": ["lap", "--car", "{dir}/car.toml", *TRACK, *FAST],
        "kers.toml": ["lap", "--kers", "{dir}/kers.toml", *TRACK, *FAST],
        "rules.toml": ["lap", "--rules", "{dir}/rules.toml", *TRACK, *FAST],
        "race.toml": RACE + ["--settings", "{dir}/race.toml"],
        "track.toml": ["lap", "--track", "{dir}/track.toml", *FAST],
        "track.csv": ["lap", "--track", "{dir}/track.csv", *FAST],
        "plan.csv": ["lap", *TRACK, *FAST, "--plan", "{dir}/plan.csv"],
        "tel.csv": ["lap", *TRACK, *FAST, "--compare-telemetry", "{dir}/tel.csv"],
    }
    cases = []
    for name, argv in targets.items():
        for k in range(3):
            blob = bytes(rng.randrange(256) for _ in range(rng.choice((1, 64, 4096))))
            # random bytes may happen to be a valid file (a blank line is valid TOML)
            cases.append(Case("raw-bytes", f"{name} #{k}", argv, {name: blob}, must_fail=False))
    return cases


def issue_cases() -> list[Case]:
    """The inputs that issue 14 names one by one."""
    lapk = ["lap", *TRACK, *FAST, "--kers", "none"]
    car = preset("hybridlap.vehicle.presets", "f1-2009")

    def car_with(**changes):
        data = car
        for path, value in changes.items():
            data = with_value(data, tuple(path.split("__")), value)
        return {"car.toml": dump_toml(data)}

    def circle(radius, bank=0.0, gradient=0.0):
        return {"track.toml": dump_toml({"name": "c", "segment": [
            {"type": "arc", "radius_m": radius, "angle_deg": 360.0, "direction": "left",
             "bank_deg": bank, "gradient_pct": gradient}]})}

    circle_lap = ["lap", "--track", "{dir}/track.toml", "--no-plots", "--kers", "none"]
    with_car = ["lap", *TRACK, *FAST, "--kers", "none", "--car", "{dir}/car.toml"]
    lift = [x * 10 for x in car["aero"]["lift_area_m2"]]
    cases = [
        Case("issue", "bank 180", circle_lap + ["--step", "5"], circle(200.0, 180.0)),
        Case("issue", "bank -90", circle_lap + ["--step", "5"], circle(200.0, -90.0)),
        Case("issue", "bank 1e6", circle_lap + ["--step", "5"], circle(200.0, 1e6)),
        Case("issue", "bank 90", circle_lap + ["--step", "5"], circle(200.0, 90.0)),
        Case("issue", "gradient 1e6", circle_lap + ["--step", "5"], circle(200.0, 0.0, 1e6)),
        Case("issue", "1e9 m circle", circle_lap, circle(1e9)),
        Case("issue", "1 km circle", circle_lap, circle(1000.0), must_fail=False),
        Case("issue", "--step 1e-9", ["lap", *TRACK, "--no-plots", "--step", "1e-9"]),
        Case("issue", "lto --resolution 1e-7", ["lto", *TRACK, *FAST, "--method", "exact",
                                                "--resolution", "1e-7"]),
        Case("issue", "race --reserve-step 1e-9", RACE + ["--reserve-step", "1e-9"]),
        Case("issue", "mass 1e9", with_car, car_with(mass__car_with_driver_kg=1e9)),
        Case("issue", "mass 1 kg", with_car, car_with(mass__car_with_driver_kg=1.0,
                                                      mass__ballast_kg=0.0)),
        Case("issue", "mu 0.01", with_car, car_with(tyre__mu_lateral=0.01, tyre__mu_traction=0.01,
                                                    tyre__mu_braking=0.01)),
        Case("issue", "mu inf", with_car, car_with(tyre__mu_lateral=float("inf"))),
        Case("issue", "cg inf", with_car, car_with(geometry__cg_height_m=float("inf"))),
        Case("issue", "air density inf", with_car, car_with(aero__air_density_kgm3=float("inf"))),
        Case("issue", "engine braking inf", with_car,
             car_with(engine__braking_torque_nm=[float("inf")] * 12)),
        Case("issue", "lift area nan", with_car,
             car_with(aero__lift_area_m2=[float("nan")] * 5)),
        Case("issue", "car_with_driver_kg '605'", with_car,
             car_with(mass__car_with_driver_kg="605")),
        Case("issue", "10x downforce", with_car, car_with(aero__lift_area_m2=lift)),
        Case("issue", "zero drag, final drive 0.5", with_car,
             car_with(aero__drag_area_m2=[0.0] * 5, gearbox__final_drive=0.5)),
        Case("issue", "brake torque 1 N m", with_car,
             car_with(brakes__max_torque_front_nm=1.0, brakes__max_torque_rear_nm=1.0)),
        Case("issue", "gear ratio nan", with_car,
             car_with(gearbox__ratios=[7.0, float("nan"), 4.756, 3.92, 3.231, 2.663, 2.194])),
        Case("issue", "BSFC (flow) nan", with_car, car_with(
            engine__fuel_map__overrun_fuel_flow_gs=float("nan"))),
        Case("issue", "E2 of 1000 t", ["lap", *TRACK, *FAST, "--kers", "{dir}/kers.toml"],
             {"kers.toml": dump_toml(with_value(preset("hybridlap.kers.presets.layouts", "E2"),
                                                ("added_mass_kg",), 1e6))}),
        Case("issue", "infinite capacitance", ["lap", *TRACK, *FAST, "--kers", "{dir}/kers.toml"],
             {"kers.toml": dump_toml(with_value(preset("hybridlap.kers.presets.layouts", "E2"),
                                                ("store", "capacitance_f"), float("inf")))}),
        Case("issue", "rules power_limit_kw '60'", ["lap", *TRACK, *FAST, "--rules",
                                                     "{dir}/rules.toml"],
             {"rules.toml": dump_toml(with_value(preset("hybridlap.kers.presets.rules",
                                                        "fia-2009"), ("power_limit_kw",), "60"))}),
        Case("issue", "--tank inf", RACE + ["--tank", "inf"]),
        Case("issue", "--tank 3", RACE + ["--tank", "3"]),
        Case("issue", "--laps 1", ["race", *TRACK, *FAST, "--laps", "1"], must_fail=False),
        Case("issue", "--laps 100000", ["race", *TRACK, *FAST, "--laps", "100000"]),
        Case("issue", "tyre change inf", RACE + ["--set", "tyre_change_s=inf"]),
        Case("issue", "compound offset nan", RACE + ["--settings", "{dir}/race.toml"],
             {"race.toml": dump_toml(with_value(RACE_SETTINGS, ("compounds", 1, "offset_s"),
                                                float("nan")))}),
        Case("issue", "compound offset -1000", RACE + ["--settings", "{dir}/race.toml"],
             {"race.toml": dump_toml(with_value(RACE_SETTINGS, ("compounds", 1, "offset_s"),
                                                -1000.0))}),
        Case("issue", "--smoothing 1e6", ["lap", "--track", str(DATABASE / "tracks" / "Monza.csv"),
                                          *FAST, "--smoothing", "1e6", "--kers", "none"]),
        Case("issue", "CSV -3_203.116", ["lap", "--track", "{dir}/track.csv", *FAST],
             {"track.csv": csv_text([r.replace("600.000", "-3_203.116", 1)
                                     for r in ellipse()])}),
        Case("issue", "M1 longest:13 fia-2014", ["lap", "--track", str(DATABASE / "racelines" /
                                                                        "Austin.csv"),
                                                  *FAST, "--kers", "M1", "--rules", "fia-2014",
                                                  "--plan", "longest:13"], must_fail=False),
        Case("issue", "fco on Monza", ["fco", "--track", str(DATABASE / "racelines" /
                                                             "Monza.csv"), *FAST],
             must_fail=False),
    ]
    return cases


CLASSES = {
    "car-file": car_cases, "kers-file": kers_cases, "rules-file": rules_cases,
    "race-settings": race_cases, "track-toml": track_toml_cases, "track-csv": track_csv_cases,
    "plan": plan_cases, "telemetry": telemetry_cases, "options": option_cases, "set": set_cases,
    "out": out_cases, "argparse": argparse_cases, "raw-bytes": raw_bytes_cases,
    "issue": issue_cases,
}


def all_cases(classes=None) -> list[Case]:
    out = []
    for name, make in CLASSES.items():
        if classes is None or name in classes:
            out += make()
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--classes", default=None, help="comma-separated classes (default all)")
    parser.add_argument("--list", action="store_true", help="list the cases, do not run them")
    parser.add_argument("--timeout", type=float, default=60.0, help="time bound per case [s]")
    parser.add_argument("--failures", type=int, default=60, help="failures to list")
    args = parser.parse_args(argv)
    classes = None if args.classes is None else set(args.classes.split(","))
    cases = all_cases(classes)
    if args.list:
        for c in cases:
            print(f"{c.klass:16s} {'must fail' if c.must_fail else 'may run':9s} {c.name}")
        print(f"{len(cases)} cases")
        return 0
    import hybridlap
    from hybridlap.compilation import compile_all

    print(f"hybridlap {hybridlap.__version__} from {Path(hybridlap.__file__).parent}", flush=True)
    t0 = time.perf_counter()
    compile_all()
    print(f"kernels ready in {time.perf_counter() - t0:.1f} s; {len(cases)} cases", flush=True)
    outcomes = []
    root = Path(tempfile.mkdtemp(prefix="hybridlap-malformed-"))
    t0 = time.perf_counter()
    try:
        for k, case in enumerate(cases):
            case.timeout = args.timeout
            outcomes.append(run_case(case, root / f"case{k:04d}"))
            shutil.rmtree(root / f"case{k:04d}", ignore_errors=True)
            if (k + 1) % 50 == 0:
                print(f"  {k + 1}/{len(cases)} in {time.perf_counter() - t0:.0f} s", flush=True)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"{len(cases)} cases in {time.perf_counter() - t0:.0f} s\n")
    print_summary(outcomes, failures=args.failures)
    return 0


if __name__ == "__main__":
    sys.exit(main())
