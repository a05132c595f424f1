"""Shared fixtures of the solver, vehicle and real-circuit tests."""

from __future__ import annotations

import pytest

import hybridlap as hl


@pytest.fixture(scope="session")
def car() -> hl.Car:
    """The built-in f1-2009 car."""
    return hl.load_car("f1-2009")
