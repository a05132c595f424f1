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
