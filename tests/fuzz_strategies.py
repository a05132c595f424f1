"""Hypothesis strategies for the fuzz suite: malformed and extreme inputs of every kind.

Grammar-aware: each strategy starts from a valid input (a built-in TOML file, a
track CSV, a plan string, a command line) and mutates it field by field with
values drawn from NaN, ±inf, numbers as text, booleans, lists, huge and tiny
magnitudes, zero, negatives and ordinary floats; raw bytes stand in for every
file kind too. Each example is a :class:`cli_harness.Case` run through the
command line (``tests/cli_harness.py``), and the error policy is the harness's
verdict: a valid result or a one-line exit-2 error, within the time bound,
with no NaN or inf in any output.

``must_fail`` is set only where the policy says the input is invalid whatever
the field: a NaN, an infinity (except where inf means "no limit"), or text in
place of a number. Any other value may run or be refused; exit 0 is then
judged on its outputs (no NaN or inf anywhere).

Used by ``tests/test_fuzz.py`` (a fixed, seeded CI budget) and
``benchmarks/fuzz.py`` (a long budget with counts).
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources

from hypothesis import strategies as st

from cli_harness import Case, dotted, dump_toml, numeric_leaves, with_value
from hybridlap.validation import RANGES

FAST = ["--step", "5", "--no-plots"]
TRACK = ["--track", "oval"]
TIMEOUT = 30.0
"""Time bound of one fuzz case [s]: a valid run on the oval takes well under 2 s."""

NO_LIMIT = {name for name, rng in RANGES["Rules"].items() if rng.infinite}
"""The rules' top-level fields whose inf means "no limit" (hybridlap.validation)."""


def _preset(package: str, name: str) -> dict:
    return tomllib.loads(resources.files(package).joinpath(f"{name}.toml").read_text("utf-8"))


def _track_toml() -> dict:
    data = _preset("hybridlap.track.data", "oval")
    for piece in data["segment"]:
        piece.setdefault("gradient_pct", 0.0)
        piece.setdefault("bank_deg", 0.0)
    return data


RACE_SETTINGS = {
    "laps": 12, "tank_kg": 110.0, "min_fuel_kg": 1.0, "refuel_rate_l_s": 12.1,
    "fuel_density_kg_l": 0.75, "tyre_change_s": 4.0, "stop_allowance_s": 1.0,
    "pit_speed_kmh": 100.0, "pit_model": "exact", "two_compounds": True,
    "compounds": [{"name": "soft", "degradation_s_per_lap": 0.06, "max_laps": 25},
                  {"name": "hard", "offset_s": 0.5, "degradation_s_per_lap": 0.02}],
}
RACE = ["race", *TRACK, *FAST, "--method", "exact", "--strategy", "none", "--stops", "2"]

FILE_KINDS = {
    # kind: (valid data, file name, argv)
    "car": (lambda: _preset("hybridlap.vehicle.presets", "f1-2009"), "car.toml",
            ["lap", "--car", "{dir}/car.toml", *TRACK, *FAST, "--kers", "none"]),
    "kers-E2": (lambda: _preset("hybridlap.kers.presets.layouts", "E2"), "kers.toml",
                ["lap", "--kers", "{dir}/kers.toml", *TRACK, *FAST]),
    "kers-M1": (lambda: _preset("hybridlap.kers.presets.layouts", "M1"), "kers.toml",
                ["lap", "--kers", "{dir}/kers.toml", *TRACK, *FAST]),
    "rules-2009": (lambda: _preset("hybridlap.kers.presets.rules", "fia-2009"), "rules.toml",
                   ["lap", "--rules", "{dir}/rules.toml", *TRACK, *FAST]),
    "rules-2014": (lambda: _preset("hybridlap.kers.presets.rules", "fia-2014"), "rules.toml",
                   ["lap", "--rules", "{dir}/rules.toml", *TRACK, *FAST]),
    "race-settings": (lambda: RACE_SETTINGS, "race.toml",
                      RACE + ["--settings", "{dir}/race.toml"]),
    "track-toml": (_track_toml, "track.toml",
                   ["lap", "--track", "{dir}/track.toml", *FAST, "--kers", "none"]),
}

_LEAVES: dict = {}


def _leaves(kind: str):
    if kind not in _LEAVES:
        data = FILE_KINDS[kind][0]()
        _LEAVES[kind] = (data, list(numeric_leaves(data)))
    return _LEAVES[kind]


# --------------------------------------------------------------------------- values

INVALID = object()
"""Marker: the drawn value is invalid for a number field whatever the field."""


def _scaled(value):
    """Strategies of numbers near, far above and far below a valid ``value``."""
    v = float(value) if value else 1.0
    return st.one_of(
        st.sampled_from([0.0, -v, v * 1e6, v * 1e-6, v * 1e300, -0.0, v * 1.0000001]),
        st.floats(min_value=-10 * abs(v) - 1, max_value=10 * abs(v) + 1,
                  allow_nan=False, allow_infinity=False),
        st.integers(min_value=-10 ** 20, max_value=10 ** 20),
    )


def number_mutation(value):
    """(new value, invalid whatever the field) for a number or list of numbers."""
    if isinstance(value, list):
        if value and isinstance(value[0], list):
            return number_mutation(value[0][0]).map(
                lambda m: ([[m[0]] + value[0][1:]] + value[1:], m[1]))
        first = value[0] if value else 1.0
        element = number_mutation(first)
        return st.one_of(
            st.tuples(st.integers(0, max(len(value) - 1, 0)), element).map(
                lambda t: (value[:t[0]] + [t[1][0]] + value[t[0] + 1:], t[1][1])),
            st.just(([], False)),                      # an empty list
            st.just((value[:1], False)),               # one element
            st.just((value + value[-1:], False)),      # a duplicate last element
            st.just((list(reversed(value)), False)),   # out of order
        )
    invalid = st.one_of(
        st.sampled_from([math.nan, math.inf, -math.inf]),
        st.sampled_from(["abc", "", "1e3", str(value), "nan"]),   # text where a number belongs
    ).map(lambda x: (x, True))
    other = st.one_of(_scaled(value), st.booleans(), st.just([value, value])).map(
        lambda x: (x, False))
    return st.one_of(invalid, other)


@st.composite
def file_mutation(draw, kinds=tuple(FILE_KINDS)):
    """A valid built-in file with one field mutated, removed, or an unknown field added."""
    kind = draw(st.sampled_from(kinds))
    data, leaves = _leaves(kind)
    _, name, argv = FILE_KINDS[kind]
    how = draw(st.sampled_from(["value", "value", "value", "remove", "unknown"]))
    path, value = draw(st.sampled_from(leaves))
    if how == "value":
        new, invalid = draw(number_mutation(value))
        if invalid and len(path) == 1 and path[0] in NO_LIMIT and new == math.inf:
            invalid = False
        mutated = with_value(data, path, new)
        label = f"{dotted(path)} = {new!r}"[:120]
    elif how == "remove":
        import copy

        mutated = copy.deepcopy(data)
        node = mutated
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
        invalid, label = False, f"{dotted(path)} removed"
    else:
        mutated = dict(data, zz_unknown_field=draw(st.sampled_from([1.0, "x", True])))
        invalid, label = True, "an unknown top-level field"
    return Case(f"file:{kind}", label, argv, {name: dump_toml(mutated)}, must_fail=invalid,
                timeout=TIMEOUT)


# --------------------------------------------------------------------------- CSV files

_CELLS = st.one_of(
    st.floats(min_value=-3000, max_value=3000, allow_nan=False).map(lambda x: f"{x:.3f}"),
    st.sampled_from(["nan", "inf", "-inf", "abc", "", "-3_203.116", "1e400", "0x10", " 5 "]),
)


def _ellipse(rows: int, scale: float) -> list[list[str]]:
    out = []
    for k in range(rows):
        t = 2 * math.pi * k / rows
        out.append([f"{scale * 600 * math.cos(t):.3f}", f"{scale * 350 * math.sin(t):.3f}",
                    "6.0", "6.0"])
    return out


@st.composite
def track_csv(draw):
    """A closed track CSV (x, y, widths) with cells replaced, rows dropped or duplicated,
    columns cut, and scaled from a metre to a megametre."""
    rows = _ellipse(draw(st.integers(3, 240)), draw(st.sampled_from([1e-3, 0.3, 1.0, 3.0, 1e4])))
    for _ in range(draw(st.integers(0, 3))):
        r = draw(st.integers(0, len(rows) - 1))
        c = draw(st.integers(0, 3))
        rows[r][c] = draw(_CELLS)
    if draw(st.booleans()):
        k = draw(st.integers(0, len(rows) - 1))
        rows.insert(k, list(rows[k]))                  # a duplicated point
    columns = draw(st.sampled_from([4, 4, 4, 2, 3, 5]))
    rows = [(r + ["1.0"])[:columns] for r in rows]
    # judged on the cells the file keeps
    invalid = any(cell in ("nan", "inf", "-inf", "abc", "1e400", "0x10", "-3_203.116", "")
                  for r in rows for cell in r)
    header = "# x_m,y_m,w_tr_right_m,w_tr_left_m" if draw(st.booleans()) else "x,y,a,b"
    text = header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"
    return Case("track-csv", f"{len(rows)} rows, {columns} columns"
                + (", bad cells" if invalid else ""),
                ["lap", "--track", "{dir}/t.csv", *FAST, "--kers", "none"], {"t.csv": text},
                must_fail=invalid, timeout=TIMEOUT)


# --------------------------------------------------------------------------- plans

_SHARE = st.one_of(st.floats(min_value=-2, max_value=2, allow_nan=False).map(repr),
                   st.sampled_from(["nan", "inf", "abc", "", "1e400", "0.5.5"]))


@st.composite
def plan_option(draw):
    """``--plan`` strings from the grammar (shares, longest, everywhere) with drawn
    values, and power-table plan CSVs with drawn cells."""
    kind = draw(st.sampled_from(["shares", "longest", "everywhere", "word", "csv"]))
    argv = ["lap", *TRACK, *FAST, "--plan"]
    if kind == "shares":
        parts = [f"{draw(st.integers(-2, 12))}={draw(_SHARE)}"
                 for _ in range(draw(st.integers(0, 4)))]
        plan = "shares:" + ",".join(parts)
        return Case("plan", plan[:100], argv + [plan], must_fail=False, timeout=TIMEOUT)
    if kind == "longest":
        n = draw(st.one_of(st.integers(-5, 40).map(str),
                           st.sampled_from(["1e9", "3.5", "abc", "", "nan"])))
        return Case("plan", f"longest:{n}", argv + [f"longest:{n}"],
                    must_fail=n in ("3.5", "abc", "", "nan") or n.startswith("-") or n == "0",
                    timeout=TIMEOUT)
    if kind == "everywhere":
        return Case("plan", "everywhere", argv + ["everywhere"], must_fail=False,
                    timeout=TIMEOUT)
    if kind == "word":
        word = draw(st.text(alphabet="abcdefgh:=,.0123456789 -", max_size=20))
        return Case("plan", repr(word), argv + [word], must_fail=False, timeout=TIMEOUT)
    rows = draw(st.lists(st.tuples(
        st.one_of(st.integers(-100, 3000).map(str), st.sampled_from(["nan", "abc", ""])),
        st.one_of(st.floats(-100, 100, allow_nan=False).map(repr),
                  st.sampled_from(["nan", "inf", "abc", ""]))), min_size=0, max_size=6))
    text = "distance_m,power_kw\n" + "".join(f"{a},{b}\n" for a, b in rows)
    # inf is a valid power ("as much as allowed"), not a valid distance
    bad = any(a in ("nan", "abc", "") or b in ("nan", "abc", "") for a, b in rows)
    return Case("plan-csv", f"{len(rows)} rows" + (", bad cells" if bad else ""),
                argv + ["{dir}/plan.csv"], {"plan.csv": text}, must_fail=bad, timeout=TIMEOUT)


# --------------------------------------------------------------------------- options

OPTIONS = {
    "lap": (["lap", *TRACK, "--no-plots"], ["--step", "--smoothing", "--initial-soc"]),
    "fco": (["fco", *TRACK, *FAST], ["--energy-step", "--power-levels", "--initial-soc"]),
    "lto": (["lto", *TRACK, *FAST], ["--zones", "--energy-unit"]),
    "race": (RACE, ["--laps", "--stops", "--tank", "--min-fuel", "--pit-speed"]),
    "race-reserve": (RACE, ["--reserve-step"]),
    "study": (["study", "zones", *TRACK, *FAST], ["--step"]),
}

_TOKENS = st.one_of(
    st.sampled_from(["abc", "nan", "inf", "-inf", "", "1e400", "0x10", "1_0", "--", "-1"]),
    st.floats(allow_nan=False, allow_infinity=False).map(repr),
    st.integers(-10 ** 12, 10 ** 12).map(str),
    st.floats(min_value=1e-12, max_value=1e12).map(lambda x: f"{x:g}"),
)


@st.composite
def option_value(draw):
    """One numeric option of a command with a drawn token (the rest valid)."""
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv, options = OPTIONS[command]
    option = draw(st.sampled_from(options))
    token = draw(_TOKENS)
    invalid = token.strip().lower() in ("abc", "nan", "inf", "-inf", "", "1e400", "0x10", "--")
    return Case(f"option:{command}", f"{option} {token!r}", list(argv) + [f"{option}={token}"],
                must_fail=invalid, timeout=TIMEOUT)


# --------------------------------------------------------------------------- --set

_SET_FIELDS = ["mass.car_with_driver_kg", "aero.drag_area_m2", "tyre.mu_lateral",
               "engine.rev_limit_rpm", "gearbox.final_drive", "environment.air_density_kg_m3",
               "no.such.field", "mass"]


@st.composite
def set_option(draw):
    """``--set FIELD=VALUE`` with drawn fields and values."""
    field = draw(st.sampled_from(_SET_FIELDS))
    token = draw(_TOKENS)
    invalid = token.strip().lower() in ("abc", "nan", "inf", "-inf", "", "1e400", "0x10", "--")
    return Case("set", f"{field}={token}"[:100],
                ["lap", *TRACK, *FAST, "--kers", "none", "--set", f"{field}={token}"],
                must_fail=invalid, timeout=TIMEOUT)


# --------------------------------------------------------------------------- raw bytes

_RAW_TARGETS = {
    "car.toml": ["lap", "--car", "{dir}/car.toml", *TRACK, *FAST],
    "kers.toml": ["lap", "--kers", "{dir}/kers.toml", *TRACK, *FAST],
    "track.csv": ["lap", "--track", "{dir}/track.csv", *FAST],
    "race.toml": RACE + ["--settings", "{dir}/race.toml"],
    "plan.csv": ["lap", *TRACK, *FAST, "--plan", "{dir}/plan.csv"],
}


@st.composite
def raw_bytes(draw):
    """Random bytes as a file of every kind (they may happen to be valid: an empty
    TOML file is)."""
    name = draw(st.sampled_from(sorted(_RAW_TARGETS)))
    blob = draw(st.binary(max_size=2048))
    return Case("raw-bytes", f"{name}: {len(blob)} bytes", _RAW_TARGETS[name], {name: blob},
                must_fail=False, timeout=TIMEOUT)


def any_case():
    """Every kind of malformed input, weighted towards the files (most fields)."""
    return st.one_of(file_mutation(), file_mutation(), file_mutation(), track_csv(),
                     plan_option(), option_value(), set_option(), raw_bytes())
