"""The race: lap tables against fuel mass (and, to come, pit stops and the strategy optimiser)."""

from .lap_table import LapTable, build_lap_table

__all__ = ["LapTable", "build_lap_table"]
