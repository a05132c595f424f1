"""The validation layer's own bookkeeping: the documented ranges and their coverage."""

from __future__ import annotations

from pathlib import Path

import pytest

import hybridlap.kers.model  # noqa: F401  (registers the KERS and rules models)
import hybridlap.race.settings  # noqa: F401
import hybridlap.vehicle.model  # noqa: F401
import hybridlap.race.montecarlo_settings  # noqa: F401
from hybridlap.config import StrictModel, field_ranges
from hybridlap.validation import RANGES, ranges_markdown

DOCS = Path(__file__).resolve().parents[1] / "docs" / "ranges.md"


def test_docs_ranges_is_the_table_of_the_code():
    """docs/ranges.md is what ``python -m hybridlap.validation`` writes today."""
    assert DOCS.read_text(encoding="utf-8").rstrip("\n") == ranges_markdown().rstrip("\n")


def _models(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _models(sub)


def numeric_fields_without_a_range() -> list[str]:
    """Every numeric field of a parameter model without a row in the table the model is
    checked against (:func:`hybridlap.config.field_ranges`: its own, or its alias's, as
    ``[tyre.front]`` takes ``[tyre]``'s). A private base (``_FlowLimit``) is never validated
    itself; its fields are checked as its subclasses'."""
    missing = []
    for model in set(_models(StrictModel)):
        if model.__name__.startswith("_"):
            continue
        for name, field in model.model_fields.items():
            kind = str(field.annotation)
            if ("float" in kind or "int" in kind) and "bool" not in kind \
                    and name not in field_ranges(model):
                missing.append(f"{model.__name__}.{name}")
    return sorted(missing)


def test_the_2009_models_have_a_range_for_every_number():
    """The car, tyre, engine, gearbox, brakes, KERS and race-settings models that issue 14
    covered: each numeric field has its documented range (the rules model is left out:
    it gained the power units' fields since)."""
    issue14 = {"Mass", "Geometry", "Aero", "Tyre", "Inertia", "Engine", "Gearbox", "Brakes",
               "Motor", "Controller", "Supercapacitor", "ElectricLayout", "RaceSettings"}
    missing = [f for f in numeric_fields_without_a_range() if f.split(".")[0] in issue14]
    assert not missing, missing


def test_every_numeric_field_has_a_range():
    missing = numeric_fields_without_a_range()
    assert not missing, f"{len(missing)} fields without a range: {missing}"


# --------------------------------------------------------------------------- enforced
def _parameter_models() -> dict[str, type]:
    """The parameter models by class name (the keys of RANGES and MODEL_ALIASES)."""
    return {m.__name__: m for m in _models(StrictModel) if not m.__name__.startswith("_")}


def _outside(rng) -> list[float]:
    """A value beyond each bound of ``rng``: the bound itself where it is open."""
    values = [rng.low if rng.low_open else rng.low - (abs(rng.low) + 1.0),
              rng.high if rng.high_open else rng.high * 2.0 + 1.0 if rng.high > 0
              else rng.high + 1.0]
    return [int(v) for v in values] if rng.integer else values


def _range_rows():
    models = _parameter_models()
    for name, cls in sorted(models.items()):
        for field, rng in sorted(field_ranges(cls).items()):
            if field not in cls.model_fields:       # [tyre.front] has some of [tyre]'s
                continue
            for value in _outside(rng):
                yield pytest.param(cls, field, rng, value, id=f"{name}.{field}={value:g}")


@pytest.mark.parametrize("cls, field, rng, value", list(_range_rows()))
def test_every_range_is_enforced_on_both_sides(cls, field, rng, value):
    """Each documented range is what validation applies: a value beyond either bound of
    a row of RANGES (under its model, or its alias's) is refused, naming the field (and
    the element of a list) and the range as docs/ranges.md writes it."""
    from pydantic import ValidationError

    from hybridlap.config import FieldProblem, _kinds

    kind = _kinds(cls)[field][0]
    data = {field: [value] if kind in ("numbers", "integers") else
            [[value]] if kind == "table" else value}
    with pytest.raises(ValidationError) as caught:
        cls.model_validate(data)
    found = []
    for err in caught.value.errors(include_url=False):
        problem = (err.get("ctx") or {}).get("error")
        if isinstance(problem, FieldProblem):     # the key path: the error's, then its own
            found.append(((tuple(err["loc"]) + problem.path)[0], problem.problem))
        elif err["loc"] and err["loc"][0] == field:
            found.append((field, err["msg"]))
    assert any(where == field and f"outside the range {rng.describe()}" in msg
               for where, msg in found), (field, value, found)


# --------------------------------------------------------------------------- the CLI
# A sample of the fields ranged for the power units and the Monte Carlo race: outside its
# range, each is one line on stderr, exit status 2, naming the source, the field, the
# value and the range, and nothing is written.

PU_2019 = ["lap", "--car", "f1-2019", "--kers", "mguk-2019", "--rules", "fia-2014:2019"]
PU_2026 = ["lap", "--car", "f1-2026", "--kers", "mguk-2026", "--rules", "fia-2026"]
MC_RACE = ["race", "--track", "two-straights", "--laps", "8", "--monte-carlo", "10", "--serial"]

SET_CASES = {
    # case: (argv, setting, the field and value as named, the range as written)
    "MGU-H share": (PU_2019, "mguh.harvest_share=0.9", "mguh.harvest_share: 0.9",
                    "outside the range 0 to 0.5"),
    "fuel mass flow": (PU_2019, "fuel_mass_flow_limit.max_kgh=5000",
                       "fuel_mass_flow_limit.max_kgh: 5000", "outside the range 1 to 1000 kg/h"),
    "battery resistance": (PU_2019, "store.internal_resistance_ohm=5",
                           "store.internal_resistance_ohm: 5", "outside the range 0 to 1 ohm"),
    "fuel heating value": (PU_2019, "engine.fuel_lower_heating_value_mjkg=120",
                           "engine.fuel_lower_heating_value_mjkg: 120",
                           "outside the range 15 to 60 MJ/kg"),
    "rules rev limit": (PU_2019, "rev_limit_rpm=100", "rev_limit_rpm: 100",
                        "outside the range 3000 to 25000 rpm (or inf: no limit)"),
    "straight-mode switch": (PU_2026, "aero.straight_mode.switch_time_s=3",
                             "aero.straight_mode.switch_time_s: 3", "outside the range 0 to 1 s"),
    "power reduction": (PU_2026, "rules.power_reduction.total_kw=5000",
                        "power_reduction.total_kw: 5000", "outside the range 1 to 2000 kW"),
    "energy flow offset": (PU_2026, "fuel_energy_flow_limit.offset_mjh=0",
                           "fuel_energy_flow_limit.offset_mjh: 0",
                           "outside the range > 0 to 45000 MJ/h"),
    "axle tyre": (["lap", "--kers", "none"], "tyre.front.mu_lateral=10",
                  "tyre.front.mu_lateral: 10", "outside the range 0.3 to 4"),
    "SC probability": (MC_RACE, "monte_carlo.sc_probability_racing_lap=1.5",
                       "monte_carlo.sc_probability_racing_lap: 1.5", "outside the range 0 to 1"),
    "SC gap": (MC_RACE, "monte_carlo.sc_gap_s=-0.5", "monte_carlo.sc_gap_s: -0.5",
               "must be >= 0: outside the range 0 to 5 s"),
}


def _one_line_exit_2(argv, tmp_path, *needles):
    from test_cli import run

    out = tmp_path / "out"
    status, stdout, stderr = run(argv + ["--step", "5", "--no-plots", "--out", str(out)])
    assert status == 2 and stdout == "", (status, stderr)
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("hybridlap: error: "), stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    assert not out.exists()


@pytest.mark.parametrize("case", sorted(SET_CASES))
def test_set_outside_a_new_range_is_a_one_line_exit_2_error(tmp_path, case):
    argv, setting, named, within = SET_CASES[case]
    _one_line_exit_2(argv + ["--set", setting], tmp_path, f"option --set: {named}: {within}")


def _preset_text(package: str, name: str) -> str:
    from importlib import resources

    return resources.files(package).joinpath(f"{name}.toml").read_text(encoding="utf-8")


RULES, LAYOUTS, CARS = ("hybridlap.kers.presets.rules", "hybridlap.kers.presets.layouts",
                        "hybridlap.vehicle.presets")
FILE_CASES = {
    # case: (preset, text replaced, by, option, the field and value as named, the range)
    "flow limit speed": ((RULES, "fia-2014"), "below_rpm = 10500.0", "below_rpm = 100.0",
                         "--rules", "fuel_mass_flow_limit.below_rpm: 100.0",
                         "outside the range 1000 to 25000 rpm"),
    "seasons": ((RULES, "fia-2014"), "seasons = [2014, 2025]", "seasons = [1900, 2025]",
                "--rules", "seasons.0: 1900", "outside the range 1950 to 2100"),
    "minimum mass of a season": ((RULES, "fia-2014"), "2019 = 743.0", "2019 = 7430.0",
                                 "--rules", "minimum_mass_kg.2019: 7430.0",
                                 "outside the range 300 to 1500 kg"),
    "battery energy": ((LAYOUTS, "mguk-2019"), "usable_energy_kj = 4000.0",
                       "usable_energy_kj = 4e6", "--kers", "store.usable_energy_kj: 4000000.0",
                       "outside the range 10 to 200000 kJ"),
    "MGU-H speed": ((CARS, "f1-2019"), "max_speed_rpm = 125000.0", "max_speed_rpm = 1e6",
                    "--car", "mguh.max_speed_rpm: 1000000.0",
                    "outside the range 10000 to 300000 rpm"),
}


@pytest.mark.parametrize("case", sorted(FILE_CASES))
def test_a_file_outside_a_new_range_is_a_one_line_exit_2_error(tmp_path, case):
    (package, name), old, new, option, named, within = FILE_CASES[case]
    text = _preset_text(package, name)
    assert text.count(old) == 1, old
    path = tmp_path / f"bad-{name}.toml"
    path.write_text(text.replace(old, new), encoding="utf-8")
    argv = list(PU_2019)
    argv[argv.index(option) + 1] = str(path)        # the file instead of the preset
    _one_line_exit_2(argv, tmp_path, f"{path}: {named}: {within}")


@pytest.mark.parametrize("table, named, within", [
    ("pit_stop_fisk = [2.4, -0.15, 90.0]", "monte_carlo.pit_stop_fisk.2: 90.0",
     "outside the range > 0 to < 60 s"),
    ("lap_time_sigma_s = 30.0", "monte_carlo.lap_time_sigma_s: 30.0",
     "outside the range 0 to 10 s"),
    ("react_within_laps = 1000", "monte_carlo.react_within_laps: 1000",
     "outside the range 0 to 500"),
    ("vsc_length_probabilities = [1.5, -0.5]", "monte_carlo.vsc_length_probabilities.0: 1.5",
     "outside the range 0 to 1"),
])
def test_race_settings_outside_a_new_range_are_one_line_exit_2_errors(tmp_path, table, named,
                                                                     within):
    path = tmp_path / "race.toml"
    path.write_text(f"[monte_carlo]\n{table}\n", encoding="utf-8")
    _one_line_exit_2(MC_RACE + ["--settings", str(path)], tmp_path, f"{path}: {named}: {within}")


def test_react_sc_takes_the_range_of_react_within_laps(tmp_path):
    """``--react-sc K`` is the settings' react_within_laps by another name: the same range,
    checked before any work (and by the API's ``react_within_laps``)."""
    from hybridlap.exceptions import ConfigError
    from hybridlap.race.montecarlo import react_window

    _one_line_exit_2(MC_RACE + ["--react-sc", "100000"], tmp_path,
                     "option --react-sc: react_sc: 100000: outside the range 0 to 500")
    assert react_window(500) == 500
    with pytest.raises(ConfigError, match=r"react_sc: -1: must be >= 0: outside the range"):
        react_window(-1)
