"""The race: lap tables against fuel, pit stops, and the race lap by lap.

The strategy optimiser (the paper's pit stop optimiser and an exact one) is
:mod:`hybridlap.optimisers.pso`.
"""

from .lap_table import LapTable, build_lap_table, refine_table
from .model import RaceModel, RaceTables, Strategy, race_laps
from .pit import PitGeometry, pit_geometry, pit_in_loss, pit_out_loss, pit_sides
from .settings import RaceSettings, TyreCompound, race_settings

__all__ = ["LapTable", "build_lap_table", "refine_table", "RaceModel", "RaceTables", "Strategy",
           "race_laps", "PitGeometry", "pit_geometry", "pit_in_loss", "pit_out_loss",
           "pit_sides", "RaceSettings", "TyreCompound", "race_settings"]
