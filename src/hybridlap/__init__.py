"""hybridlap: lap-time, energy and race-strategy simulation of KERS Formula 1 cars.

Method after SAE 2008-01-2964, "Racing Simulation of a Formula 1 Vehicle with
Kinetic Energy Recovery System" (A. Sorniotti, M. Curto, 2008).

Quick start::

    import hybridlap as hl
    car = hl.load_car("f1-2009")
    track = hl.load_track("hybridlap-park", step=1.0)
    lap = hl.simulate_lap(car, track)
    print(lap.lap_time, lap.fuel_used)
    lap.channels   # pandas DataFrame, one row per segment
"""

from __future__ import annotations

import logging

from .exceptions import (ConfigError, HybridlapError, HybridlapInputError, InfeasibleError,
                         TrackError, VehicleError)
from .solver.lap import LapResult, simulate_lap
from .track import PitLane, Track, list_tracks, load_track
from .vehicle import Car, list_cars, load_car

__version__ = "0.1.0"

logging.getLogger("hybridlap").addHandler(logging.NullHandler())

__all__ = [
    "Car", "Track", "PitLane", "LapResult",
    "load_car", "load_track", "list_cars", "list_tracks", "simulate_lap",
    "HybridlapError", "HybridlapInputError", "TrackError", "VehicleError", "ConfigError",
    "InfeasibleError", "__version__",
]
