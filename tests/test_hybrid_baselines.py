"""The hybrid-era baseline strategies (issue 13, item 4): FCFB, LS, LBP, corner-exit
deployment, a fixed lift-and-coast rule and a fixed super-clipping rule, in qualifying
and sustaining mode.

Each check is made on the lap that the reported plan gives when ``simulate_lap``
replays it (and when its plan CSV is read back), not on the table's own figures: the
lap time, the end's state of charge against the start's, the rules' limits at every
segment and node, where the harvest came from, and the lift-and-coast distance the
kernel drove against the one the rule asked for.
"""

from __future__ import annotations

import numpy as np
import pytest

import hybridlap as hl
from helpers import DATABASE
from hybridlap.exceptions import ConfigError
from hybridlap.kers.plan import read_power_csv, write_plan_csv
from hybridlap.optimisers import hybrid_baselines as hb
from hybridlap.solver.lap import lap_zones
from hybridlap.solver.records import (KMODE_DRIVE_HARVEST, KMODE_LIFT_COAST, MODE_BRAKING,
                                      MODE_COAST)

needs_database = pytest.mark.skipif(not (DATABASE / "racelines").is_dir(),
                                    reason="racetrack database not available")

UNITS = {"f1-2026": ("mguk-2026", "fia-2026"), "f1-2019": ("mguk-2019", "fia-2014")}
CASES = [("f1-2026", "kers-oval", "qualifying"), ("f1-2026", "kers-oval", "sustaining"),
         pytest.param("f1-2026", "Catalunya", "qualifying", marks=needs_database),
         pytest.param("f1-2026", "Catalunya", "sustaining", marks=needs_database),
         pytest.param("f1-2019", "Catalunya", "sustaining", marks=needs_database)]
_TABLES = {}


def _track(circuit):
    if circuit == "Catalunya":
        return hl.load_track(DATABASE / "racelines" / "Catalunya.csv", step=4.0)
    return hl.load_track(circuit, step=2.0)


def table(car_name, circuit, mode, **options):
    """The baselines of one case with each plan replayed by simulate_lap (cached)."""
    key = (car_name, circuit, mode, tuple(sorted(options.items())))
    if key not in _TABLES:
        car, track = hl.load_car(car_name), _track(circuit)
        kers, rules = UNITS[car_name]
        df = hb.hybrid_baselines(car, track, kers, rules, mode, **options)
        laps = [hl.simulate_lap(car, track, kers=kers, rules=rules, plan=p,
                                initial_soc=df.attrs["soc_start"]) for p in df["plan"]]
        _TABLES[key] = (car, track, df, laps)
    return _TABLES[key]


@pytest.mark.parametrize("car_name, circuit, mode", CASES)
def test_each_plan_replays_its_lap_time_also_from_its_csv(car_name, circuit, mode, tmp_path):
    car, track, df, laps = table(car_name, circuit, mode)
    assert list(df["name"]) == list(hb.STRATEGIES)
    kers, rules = UNITS[car_name]
    for row, lap in zip(df.itertuples(), laps):
        assert lap.lap_time == pytest.approx(row.lap_time_s, abs=1e-9), row.name
        e = lap.energy_by_mode()
        assert e["deployed"] / 1e6 == pytest.approx(row.deployed_mj, abs=1e-9)
        assert e["harvested"] / 1e6 == pytest.approx(row.harvested_mj, abs=1e-9)
        path = write_plan_csv(row.plan, track.distance, tmp_path / f"{row.name}.csv")
        again = hl.simulate_lap(car, track, kers=kers, rules=rules,
                                plan=read_power_csv(path, track.distance),
                                initial_soc=df.attrs["soc_start"])
        assert again.lap_time == pytest.approx(row.lap_time_s, abs=1e-9), row.name
    # every baseline deploys, and each that harvests only under braking (for free) is
    # faster than the same lap without deployment (the lift costs time: with f1-2019 on
    # Catalunya, sustaining, the lift rule is slower than no deployment at all)
    assert (df["deployed_mj"] > 0.1).all()
    free = df[df["braking_only"]]
    assert len(free) == 4 and (free["lap_time_s"] < df.attrs["no_deployment_lap_s"]).all()


@pytest.mark.parametrize("car_name, circuit, mode", CASES)
def test_the_end_meets_the_modes_target(car_name, circuit, mode):
    """Sustaining: the store ends within 1 kJ of where it started. Qualifying: within
    1 kJ of the window's bottom (the lap spent all it could), unless the strategy
    deploys wherever its rule lets it (its scalar at the largest) and still cannot."""
    _, _, df, laps = table(car_name, circuit, mode)
    assert df[df["braking_only"]]["on_target"].all()
    for row, lap in zip(df.itertuples(), laps):
        usable = lap.setup.arrays.usable(lap.kers.store_energy)
        assert usable[0] == pytest.approx(df.attrs["soc_start"] * 4e6, abs=1e-6)
        if not row.on_target:
            assert row.scalar == row.scalar_max and usable[-1] > hb.TOLERANCE
            assert mode == "qualifying" and row.name in ("lift-coast", "superclip")
        elif mode == "sustaining":
            assert abs(usable[-1] - usable[0]) <= hb.TOLERANCE, row.name
        else:
            assert 0.0 <= usable[-1] <= hb.TOLERANCE, row.name
        assert usable[-1] / 1e6 == pytest.approx(row.soc_end_mj, abs=1e-12)


@pytest.mark.parametrize("car_name, circuit, mode", CASES)
def test_rule_limits_hold_at_every_segment(car_name, circuit, mode):
    """The MGU-K's power (fia-2026: 350 kW electrical DC, 339.5 kW at the shaft at 0.97;
    fia-2014: 120 kW at the motor), the per-lap recharge (8.5 MJ; 2 MJ) and release
    (none; 4 MJ), and the store inside its 4 MJ window at every node."""
    _, _, df, laps = table(car_name, circuit, mode)
    limits = {"f1-2026": (350e3, 0.97, 8.5e6, np.inf), "f1-2019": (120e3, 1.0, 2e6, 4e6)}
    power, factor, recharge, release = limits[car_name]
    for lap in laps:
        rec, k, a = lap.setup.arrays.record, lap.kers, lap.arrays
        v, f = a.speed, k.kers_force
        eta_t = rec.transmission_efficiency * lap.setup.car_arrays.driveline_efficiency
        mean, top = 0.5 * (v[:-1] + v[1:]), np.maximum(v[:-1], v[1:])
        shaft = np.where(f > 0, f * mean / eta_t, -f * top * eta_t)    # at the motor [W]
        assert shaft.max() <= power * factor * (1 + 1e-9)
        assert (shaft / factor).max() <= power * (1 + 1e-9)           # the rule's own point
        assert k.recovered <= recharge * (1 + 1e-9) and k.released <= release * (1 + 1e-9)
        assert k.store_energy.min() >= rec.energy_min - 1e-6
        assert k.store_energy.max() <= rec.energy_max + 1e-6
        assert rec.energy_max - rec.energy_min == pytest.approx(4e6)


@pytest.mark.parametrize("car_name, circuit, mode", CASES)
def test_braking_only_strategies_harvest_only_under_braking(car_name, circuit, mode):
    _, _, df, laps = table(car_name, circuit, mode)
    for row, lap in zip(df.itertuples(), laps):
        km = lap.kers.kers_mode
        if not row.braking_only:
            continue
        e = lap.energy_by_mode()
        assert e["superclip"] == e["lift_coast"] == e["part_throttle"] == 0.0, row.name
        assert not np.any((km == KMODE_DRIVE_HARVEST) | (km == KMODE_LIFT_COAST)), row.name
        assert row.superclip_m == row.lift_coast_m == 0.0
        assert e["braking"] > 0.0
        assert np.all(lap.kers.kers_force[lap.arrays.mode != MODE_BRAKING] >= 0.0)


def _coasted(lift, mode):
    """Per run of lift flags, the segments coasted from its start before braking."""
    out, n = [], lift.size
    starts = [i for i in range(n) if lift[i] == 1 and lift[i - 1] == 0]
    for s in starts:
        j = s
        while lift[j % n] == 1 and mode[j % n] == MODE_COAST:
            j += 1
        out.append(j - s)
    return np.array(out)


@pytest.mark.parametrize("lift_m", [60.0, 100.0])
@pytest.mark.parametrize("mode", ["qualifying", "sustaining"])
def test_lift_rule_coasts_the_distance_it_asks_for(lift_m, mode):
    """Before every braking point from above 250 km/h the lap the plan gives coasts,
    harvesting, ``lift_m`` metres (to a segment) before it brakes; nowhere else."""
    car, track, df, laps = table("f1-2026", "kers-oval", mode, lift_m=lift_m)
    row = df.set_index("name").loc["lift-coast"]
    lap = laps[list(df["name"]).index("lift-coast")]
    base = lap.baseline.arrays
    zones = lap_zones(base, track, periodic=True)
    fast = zones[(zones["kind"] == "braking") & (zones["entry_speed"] * 3.6 > 250.0)]
    coasted = _coasted(row["plan"].lift_coast, lap.arrays.mode)
    assert coasted.size == len(fast) >= 1
    target = round(lift_m / track.step)
    assert np.all(np.abs(coasted - target) <= 1), (coasted, target)
    assert row["lift_coast_m"] == pytest.approx(coasted.sum() * track.step)
    assert row["harvested_lift_coast_mj"] > 0.0 and row["superclip_m"] == 0.0


@pytest.mark.parametrize("mode", ["qualifying", "sustaining"])
def test_superclip_rule_clips_from_where_it_asks_until_braking(mode):
    """Super-clipping only in the runs the plan asks it (-inf) and never lifting; in
    sustaining mode (the store never full) each run clips from its start at least the
    100 m asked, and at most what the slower car drives past the merged lap's braking
    point before it brakes."""
    car, track, df, laps = table("f1-2026", "kers-oval", mode)
    row = df.set_index("name").loc["superclip"]
    lap = laps[list(df["name"]).index("superclip")]
    asked = np.isneginf(row["plan"].request)
    km = lap.kers.kers_mode
    assert not np.any((km == KMODE_DRIVE_HARVEST) & ~asked)
    assert not np.any(km == KMODE_LIFT_COAST) and row["harvested_lift_coast_mj"] == 0.0
    assert row["harvested_superclip_mj"] > 0.0 and row["superclip_m"] > 0.0
    if mode == "sustaining":
        n = asked.size
        starts = [i for i in range(n) if asked[i] and not asked[i - 1]]
        assert len(starts) >= 1
        target = round(hb.SUPERCLIP_M / track.step)
        for s in starts:
            j = s
            while km[j % n] == KMODE_DRIVE_HARVEST:
                j += 1
            assert target <= j - s <= 1.25 * target, (s, j - s, target)


def test_a_lap_the_kernel_cannot_close_is_driven_a_nudge_away():
    """drive_near: the scalar of the first plan the kernel can drive, in the order of
    NUDGES and within 0 and x_max; the kernel's error when none can be driven."""
    from hybridlap.exceptions import InfeasibleError
    failing = {2.0, 2.001, 9.999}

    def drive(x):
        if x in failing or x > 100.0:
            raise InfeasibleError(f"flying lap did not close at {x}")
        return f"plan {x}", f"lap {x}"

    strategy = hb.Strategy("test", "a test", "x", 10.0, drive)
    assert hb.drive_near(strategy, 5.0) == (5.0, "plan 5.0", "lap 5.0")
    assert hb.drive_near(strategy, 2.0)[0] == pytest.approx(1.999)
    assert hb.drive_near(strategy, 10.0)[0] == 10.0
    assert hb.drive_near(strategy, 9.999)[0] == 10.0       # + a thousandth, at x_max
    strategy.x_max = 1000.0
    with pytest.raises(InfeasibleError, match="did not close"):
        hb.drive_near(strategy, 500.0)


@pytest.mark.parametrize("options, field", [({"mode": "race"}, "mode"),
                                            ({"soc_start": 1.5}, "soc_start"),
                                            ({"strategies": ["FCFB", "magic"]}, "strategies")])
def test_bad_arguments_are_one_line_errors(options, field):
    track = hl.load_track("kers-oval", step=5.0)
    args = {"mode": "qualifying", **options}
    with pytest.raises(ConfigError) as err:
        hb.hybrid_baselines("f1-2026", track, "mguk-2026", "fia-2026", **args)
    assert field in str(err.value) and "\n" not in str(err.value)
