"""One zone numbering everywhere (issue 14): the lap's zones, the LTO's zone table,
``study zones``, the plan forms and the CLI files name the same stretch of track by
the same number; the straight over the start line is one zone; no traction zone is
shorter than :data:`hybridlap.zone_numbering.MIN_ZONE_LENGTH` unless it is real (the
engine at full throttle in it).

Every racing line of the racetrack database at a 2 m step; one LTO problem and one
lap per circuit, shared by the tests (the LTO at a 20 kJ grid: the numbering does
not depend on it).
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import hybridlap as hl
from hybridlap import cli
from hybridlap.kers.plan import parse_plan
from hybridlap.optimisers.lto import LTOProblem
from hybridlap.optimisers.studies import zone_analysis
from hybridlap.plotting.common import zones_of
from hybridlap.solver.lap import FULL_THROTTLE
from hybridlap.solver.records import MODE_BRAKING
from hybridlap.zone_numbering import MIN_ZONE_LENGTH, number_zones, zone_segments

DATABASE = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "racetrack-database"
RACELINES = sorted(DATABASE.glob("racelines/*.csv")) if DATABASE.is_dir() else []
BRIDGES = {"Suzuka": 1}
STEP = 2.0
RESOLUTION = 20e3
NAMES = [f.stem for f in RACELINES]
KEY = ["zone", "start_index", "end_index"]

needs_database = pytest.mark.skipif(len(RACELINES) != 25,
                                    reason="racetrack-database racing lines absent")


@functools.lru_cache(maxsize=None)
def circuit(name: str):
    """(track, LTO problem, the LTO car's lap without deployment) of a racing line."""
    track = hl.load_track(DATABASE / "racelines" / f"{name}.csv", step=STEP,
                          bridges=BRIDGES.get(name, 0))
    car = hl.load_car("f1-2009")
    problem = LTOProblem(car, track, workers=1, resolution=RESOLUTION)
    lap = hl.simulate_lap(car, track, kers="E2", rules="fia-2009", plan="none")
    return track, problem, lap


def traction(zones: pd.DataFrame) -> pd.DataFrame:
    return zones[zones["kind"] == "traction"].reset_index(drop=True)


# --------------------------------------------------------------------------- the rules

def test_a_sliver_joins_its_braking_neighbours_unless_real():
    """Hand-made laps: a 1 m part-throttle run between two braking runs is part of one
    braking zone; at full throttle it stays a traction zone; the run over the line of a
    flying lap is one zone, zone 1, and two on a standing lap."""
    n = 100
    distance = np.arange(n + 1, dtype=float)          # 1 m segments
    speed = np.linspace(30.0, 60.0, n + 1)
    braking = np.zeros(n, dtype=bool)
    braking[40:50] = True
    braking[51:60] = True                             # segment 50: a 1 m sliver
    none = np.zeros(n, dtype=bool)
    z = number_zones(braking, none, distance, speed, periodic=True)
    assert list(z["kind"]) == ["traction", "braking"]
    assert list(z["zone"]) == [1, 1]
    assert (z.loc[0, "start_index"], z.loc[0, "end_index"]) == (60, 40)     # over the line
    assert z.loc[0, "length"] == 80.0 and z.loc[1, "length"] == 20.0
    full = none.copy()
    full[50] = True
    z = number_zones(braking, full, distance, speed, periodic=True)
    assert list(z["kind"]) == ["traction", "braking", "traction", "braking"]
    assert list(z["zone"]) == [1, 1, 2, 2]
    z = number_zones(braking, none, distance, speed, periodic=False)
    assert list(z["kind"]) == ["traction", "braking", "traction"]
    assert list(z["zone"]) == [1, 1, 2]
    assert list(z["start_index"]) == [0, 40, 60] and list(z["end_index"]) == [40, 60, 100]
    # a sliver of MIN_ZONE_LENGTH is a zone
    long = int(MIN_ZONE_LENGTH)
    braking = np.zeros(n, dtype=bool)
    braking[10:20] = True
    braking[20 + long:30 + long] = True
    z = number_zones(braking, none, distance, speed, periodic=True)
    assert list(z["kind"]) == ["traction", "braking", "traction", "braking"]


def test_a_plan_in_the_zone_over_the_line_deploys_from_its_start():
    """two-straights starts on its main straight: zone 1 is that straight, and its
    share is spent from the zone's start before the line, going on after the line
    only with what the part before it could not release."""
    car = hl.load_car("f1-2009")
    track = hl.load_track("two-straights", step=2.0)
    problem = LTOProblem(car, track, workers=1)
    z1 = problem.zone_table.iloc[0]
    s, e, n = int(z1["start_index"]), int(z1["end_index"]), track.n_segments
    assert z1["zone"] == 1 and e < s
    inside = np.zeros(n, dtype=bool)
    inside[zone_segments(s, e, n)] = True
    for share in (0.1, 0.5):
        lap = hl.simulate_lap(car, track, kers="E2", rules="fia-2009", plan=f"shares:1={share}")
        deploy = lap.kers.kers_force > 0.0
        assert deploy.any() and not deploy[~inside].any()
        before, after = lap.kers.zone_spent                  # the two budgets of zone 1
        assert before + after == pytest.approx(share * 400e3, rel=1e-9)
        assert lap.kers.released == pytest.approx(share * 400e3, rel=1e-9)
        assert deploy[s]                                     # from the zone's start
        if after == 0.0:
            assert not deploy[:e].any()
        else:
            # the part before the line deployed all it could: every segment of it
            assert deploy[s:n].all() and deploy[:e].any()
    assert after > 0.0                                       # 200 kJ do not fit before


# --------------------------------------------------------------------------- 25 circuits

@needs_database
@pytest.mark.parametrize("name", NAMES)
def test_lap_lto_study_and_figures_number_the_zones_alike(name):
    track, problem, lap = circuit(name)
    lto = problem.zone_table[KEY]
    assert list(lto["zone"]) == list(range(1, len(lto) + 1))
    for zones in (lap.zones, lap.baseline.zones, zones_of(problem.base, track)):
        pd.testing.assert_frame_equal(traction(zones)[KEY], lto, check_dtype=False)
    study = zone_analysis(problem.car, track, problem=problem)
    rows = problem.zone_table
    assert list(study["zone"]) == list(rows["zone"])
    assert np.array_equal(study["start_distance_m"], rows["start_distance"])
    assert np.array_equal(study["length_m"], rows["length"])
    # every plan form reads the same table: zone k of a zones: plan is the LTO's zone k
    n = track.n_segments
    for k in (1, len(rows)):
        plan = parse_plan(f"zones:{k}", rows, n, track.distance, problem.lap_energy)
        segments = zone_segments(int(rows.loc[k - 1, "start_index"]),
                                 int(rows.loc[k - 1, "end_index"]), n)
        assert np.array_equal(np.flatnonzero(plan.budget_zone >= 0), np.sort(segments))


@needs_database
@pytest.mark.parametrize("name", NAMES)
def test_zones_tile_the_lap_and_no_traction_zone_is_an_artefact(name):
    """The zones cover the lap once, kinds alternating round it, one zone over the line
    at most; a traction zone under MIN_ZONE_LENGTH has a full-throttle segment; every
    traction segment of a braking zone lies in a part-throttle run under the minimum."""
    track, problem, lap = circuit(name)
    n = track.n_segments
    zones, base = lap.baseline.zones, problem.base
    assert sum(zones["length"]) == pytest.approx(track.length, rel=1e-12)
    covered = np.zeros(n, dtype=int)
    for row in zones.itertuples():
        covered[zone_segments(row.start_index, row.end_index, n)] += 1
    assert np.all(covered == 1)
    kinds = list(zones["kind"])
    assert all(a != b for a, b in zip(kinds, kinds[1:] + kinds[:1])) or len(kinds) == 1
    assert int((zones["end_index"] <= zones["start_index"]).sum()) <= 1
    braking = base.mode == MODE_BRAKING
    full = base.throttle >= FULL_THROTTLE
    for row in zones.itertuples():
        seg = zone_segments(row.start_index, row.end_index, n)
        if row.kind == "traction":
            assert not braking[seg].any()
            assert row.length >= MIN_ZONE_LENGTH or full[seg].any(), (name, row)
        else:
            assert braking[seg[0]] and braking[seg[-1]]
            inside = np.flatnonzero(~braking[seg])
            for r in np.split(inside, np.flatnonzero(np.diff(inside) > 1) + 1):
                if r.size:
                    assert r.size * track.step < MIN_ZONE_LENGTH and not full[seg[r]].any()


@needs_database
def test_the_minimum_length_merges_slivers_and_keeps_real_short_zones():
    """Over the 25 circuits the minimum does work both ways: some braking zones hold a
    merged sliver, and some traction zones under the minimum are kept as real."""
    merged = kept = 0
    for name in NAMES:
        track, problem, lap = circuit(name)
        n, base = track.n_segments, problem.base
        for row in lap.baseline.zones.itertuples():
            seg = zone_segments(row.start_index, row.end_index, n)
            if row.kind == "braking":
                merged += int(np.any(base.mode[seg] != MODE_BRAKING))
            elif row.length < MIN_ZONE_LENGTH:
                kept += 1
    assert merged >= 10 and kept >= 1, (merged, kept)


@needs_database
def test_monza_has_one_count_and_catalunya_no_one_metre_zone():
    """The issue's two cases: Monza's lap and LTO count the same traction zones (the
    start straight one zone), and Catalunya's study has no zone of a few metres."""
    _, problem, lap = circuit("Monza")
    assert len(traction(lap.zones)) == len(problem.zone_table)
    assert problem.zone_table.loc[0, "end_index"] < problem.zone_table.loc[0, "start_index"]
    _, problem, _ = circuit("Catalunya")
    short = problem.zone_table[problem.zone_table["length"] < MIN_ZONE_LENGTH]
    assert short.empty, short


# --------------------------------------------------------------------------- the CLI files

def run_json(argv: list[str]) -> dict:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = cli.main([*argv, "--json"])
    assert status == 0, err.getvalue()
    return json.loads(out.getvalue())


@needs_database
def test_lap_zones_csv_and_lto_files_agree_on_monza(tmp_path):
    """lto's zones.csv and plan.txt, and lap's zones.csv of the lap plan.txt replays,
    name the same zones: each LTO zone's start and length is the lap's zone of that
    number, and plan.txt's shares are zones.csv's."""
    track = ["--track", str(DATABASE / "racelines" / "Monza.csv"), "--step", str(STEP)]
    sm = run_json(["lto", *track, "--resolution", str(RESOLUTION / 1e3), "--no-plots",
                   "--out", str(tmp_path / "lto")])
    chart = pd.read_csv(tmp_path / "lto" / "zones.csv")
    text = (tmp_path / "lto" / "plan.txt").read_text(encoding="utf-8").strip()
    shares = {int(k): float(v) for k, v in (item.split("=") for item in
                                            text.removeprefix("lto:").split(","))}
    assert {z: s for z, s in shares.items() if s > 0} == pytest.approx(
        dict(zip(chart["zone"], chart["kers_energy_pct"] / 100.0)), rel=1e-9)
    lap = run_json(["lap", *track, "--kers", "E2", "--rules", "fia-2009",
                    "--plan", str(tmp_path / "lto" / "plan.txt"), "--no-plots",
                    "--out", str(tmp_path / "lap")])
    assert lap["lap_time_s"] == sm["lap_time_s"]
    zones = pd.read_csv(tmp_path / "lap" / "zones.csv")
    tz = traction(zones).set_index("zone")
    assert lap["traction_zones"] == len(tz) == len(circuit("Monza")[1].zone_table)
    for row in chart.itertuples():
        assert tz.loc[row.zone, "start_distance_m"] == pytest.approx(row.start_distance_m,
                                                                     abs=1e-6)
    first = tz.loc[1]
    assert first["end_index"] < first["start_index"]           # the start straight
