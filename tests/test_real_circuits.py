"""Flying laps of the f1-2009 car on every circuit of the racetrack database."""

from __future__ import annotations

from pathlib import Path

import pytest

import hybridlap as hl

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
BRIDGES = {"Suzuka": 1}      # circuits that pass over themselves
OVALS = {"IMS"}              # the Indianapolis oval: flat out, far above road-course speeds


def circuit_files() -> list[Path]:
    if not DATABASE.is_dir():
        return []
    return sorted(DATABASE.glob("racelines/*.csv")) + sorted(DATABASE.glob("tracks/*.csv"))


FILES = circuit_files()
pytestmark = pytest.mark.skipif(not DATABASE.is_dir(), reason="racetrack-database folder absent")


def test_database_is_complete():
    assert len([f for f in FILES if f.parent.name == "racelines"]) == 25
    assert len([f for f in FILES if f.parent.name == "tracks"]) == 25


@pytest.mark.parametrize("path", FILES, ids=[f"{f.parent.name}/{f.stem}" for f in FILES])
def test_flying_lap_average_speed_is_plausible(car, path):
    track = hl.load_track(path, step=2.0, bridges=BRIDGES.get(path.stem, 0))
    lap = hl.simulate_lap(car, track)
    average = lap.average_speed * 3.6
    low, high = (260.0, car.top_speed_at_rev_limit() * 3.6) if path.stem in OVALS else (150.0, 260.0)
    assert low < average < high, f"{path.stem}: {average:.1f} km/h over {track.length:.0f} m"
    assert abs(lap.arrays.speed[-1] - lap.arrays.speed[0]) < 1e-6
