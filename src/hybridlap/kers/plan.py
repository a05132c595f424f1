"""KERS deployment plans: where along the lap the driver asks for the boost.

A plan is, per segment, the power requested at the wheels [W] (``inf`` asks for
as much as the rules, the machine and the store allow) and, optionally, an
energy budget per zone [J, at the rule's release point]. The paper's default
(SAE 2008-01-2964, "KERS lap") deploys in chosen traction zones from the zone's
start at maximum power until the zone's share of the lap energy is spent.

Zones for planning are the traction zones of the merged lap without KERS, numbered
as everywhere else (:mod:`hybridlap.zone_numbering`): from 1 in lap order from the
line, a zone over the start line being one zone. Such a zone's share is deployed, as
every zone's, from its start (before the line) at maximum power until spent; the
kernel books the part after the line under a budget of its own, since the per-lap
release limit starts again at the line, and :func:`hybridlap.solver.lap.split_at_line`
fills that budget with what the part before the line did not spend.
"""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..exceptions import ConfigError, HybridlapInputError, input_error
from ..validation import RANGES, check_size, parse_number, range_problem
from ..zone_numbering import zone_segments

DEFAULT_PLAN = "longest:3"
"""The deployment plan of a KERS lap unless told otherwise: the three longest traction
zones, equal shares of the lap energy, each from its start at full power."""


@dataclass(frozen=True)
class DeploymentPlan:
    """A deployment plan in kernel form.

    Attributes
    ----------
    request : ndarray, shape (N,)
        Requested KERS power at the wheels per segment [W], signed: > 0 deploys
        (``inf`` for as much as allowed), < 0 harvests while the car drives
        (the engine's unused force first, then a cut of the drive: ``-inf``
        for as much as allowed); braking segments always regenerate as much
        as allowed.
    budget_zone : ndarray of int64, shape (N,)
        Index into ``budget`` for segments under a zone budget, -1 elsewhere.
    budget : ndarray, shape (Z,)
        Energy budget of each budgeted zone [J].
    description : str
        What the plan is, for reports.
    lift_coast : ndarray of int8, shape (N,) or (0,)
        1 where the driver lifts and coasts (throttle closed, engine braking,
        the machine harvesting as much as allowed); empty for none.
    zones : tuple of int
        The 1-based traction zone numbers the plan uses, if it is zone-based.
    shares : tuple of float
        Their shares of the lap energy.
    skip_saturated : bool
        Deploy nothing where the engine alone already saturates the rear tyres
        (except to fill an upshift's torque cut): the exact LTO's within-zone
        choice, so that its plan replays its lap.
    harvest_spare : bool
        With ``skip_saturated``: on those segments the machine harvests, instead, the
        engine's force that the tyres do not take (part-throttle harvesting, the drive
        uncut): the energy optimiser's choice (:mod:`hybridlap.optimisers.energy`).
    line_split : tuple of int
        ``(before, after)``: the budgets of a chosen zone over the start line, its part
        before the line and its part after, when the zone's energy is still all on
        ``before``, to be shared by :func:`hybridlap.solver.lap.split_at_line` before
        the lap is driven; () otherwise.
    """

    request: np.ndarray
    budget_zone: np.ndarray
    budget: np.ndarray
    description: str
    zones: tuple[int, ...] = field(default=())
    shares: tuple[float, ...] = field(default=())
    lift_coast: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))
    skip_saturated: bool = False
    harvest_spare: bool = False
    line_split: tuple[int, ...] = field(default=())


def traction_zones(zones: pd.DataFrame) -> pd.DataFrame:
    """The traction zones of a lap's zone table (:func:`hybridlap.zone_numbering.number_zones`),
    with their numbers."""
    return zones[zones["kind"] == "traction"].reset_index(drop=True)


def no_plan(n: int) -> DeploymentPlan:
    """Never deploy."""
    return DeploymentPlan(np.zeros(n), np.full(n, -1, dtype=np.int64), np.zeros(0), "no deployment")


def power_plan(request: np.ndarray, description: str = "per-segment power request",
               lift_coast: np.ndarray | None = None) -> DeploymentPlan:
    """The general form: a signed power request at the wheels per segment [W] (> 0
    deploy, < 0 harvest while driving, ``±inf`` for as much as allowed) and, optionally,
    the lift-and-coast flags per segment (1: lift and coast)."""
    request = np.ascontiguousarray(request, dtype=float)
    if request.ndim != 1 or np.any(np.isnan(request)):
        raise input_error(ConfigError, "plan", "request", "values", "must be numbers, not NaN")
    n = request.size
    lift = np.zeros(0, dtype=np.int8)
    if lift_coast is not None:
        lift = np.ascontiguousarray(lift_coast, dtype=np.int8)
        if lift.shape != (n,) or np.any((lift != 0) & (lift != 1)):
            raise input_error(ConfigError, "plan", "lift_coast", lift.shape,
                              f"must be 0 or 1 for each of the {n} segments")
        if not lift.any():
            lift = np.zeros(0, dtype=np.int8)
    return DeploymentPlan(request, np.full(n, -1, dtype=np.int64), np.zeros(0), description,
                          lift_coast=lift)


def zone_plan(zones: pd.DataFrame, n: int, zone_numbers: list[int], shares: list[float],
              lap_energy: float, description: str | None = None,
              offsets: list[float] | None = None, step: float = 0.0) -> DeploymentPlan:
    """The paper's plan: in each chosen zone, from its start, at maximum power,
    until its share of ``lap_energy`` [J] is spent.

    Parameters
    ----------
    zones : DataFrame
        Traction zones from :func:`traction_zones`.
    n : int
        Number of segments.
    zone_numbers : list of int
        1-based zone numbers.
    shares : list of float
        Share of the lap energy per chosen zone (each ≥ 0, sum ≤ 1).
    lap_energy : float
        The energy to distribute, normally the rules' release limit [J].
    offsets : list of float, optional
        Per chosen zone, the distance from its start where deployment begins [m]
        (default 0), with ``step`` the segment length [m].

    A zone over the start line gets a second budget for its part after the line
    (:attr:`DeploymentPlan.line_split`).
    """
    if len(zone_numbers) != len(shares):
        raise input_error(ConfigError, "plan", "shares", shares, "need one share per zone")
    if not all(0.0 <= s <= 1.0 for s in shares) or not sum(shares) <= 1.0 + 1e-9:
        raise input_error(ConfigError, "plan", "shares", shares, "must be >= 0 and sum to <= 1")
    request = np.zeros(n)
    budget_zone = np.full(n, -1, dtype=np.int64)
    budget = np.zeros(len(zone_numbers))
    split: tuple[int, ...] = ()
    by_number = zones.set_index("zone")
    for j, (z, share) in enumerate(zip(zone_numbers, shares)):
        if z not in by_number.index:
            raise input_error(ConfigError, "plan", "zone", z,
                              f"no such traction zone (1-{len(zones)})")
        row = by_number.loc[z]
        s, e = int(row["start_index"]), int(row["end_index"])
        segments = zone_segments(s, e, n)
        skip = 0 if offsets is None else min(int(round(offsets[j] / step)), segments.size)
        request[segments[skip:]] = np.inf
        budget_zone[segments] = j
        budget[j] = share * lap_energy
        if e <= s and e > 0:
            split = (j, budget.size)
            budget = np.append(budget, 0.0)
            budget_zone[:e] = split[1]
    text = description or "zones " + ", ".join(f"{z}:{s:.0%}" for z, s in zip(zone_numbers, shares))
    return DeploymentPlan(request, budget_zone, budget, text, tuple(zone_numbers), tuple(shares),
                          line_split=split)


def longest_zones_plan(zones: pd.DataFrame, n: int, count: int, lap_energy: float) -> DeploymentPlan:
    """The ``count`` longest traction zones, equal shares: the default plan."""
    longest = zones.sort_values("length", ascending=False).head(max(count, 1))
    numbers = sorted(int(z) for z in longest["zone"])
    shares = [1.0 / len(numbers)] * len(numbers)
    return zone_plan(zones, n, numbers, shares, lap_energy,
                     f"{len(numbers)} longest zones {numbers}, equal shares")


def everywhere_plan(n: int) -> DeploymentPlan:
    """Deploy in every traction segment from the first until the lap limit is spent."""
    return DeploymentPlan(np.full(n, np.inf), np.full(n, -1, dtype=np.int64), np.zeros(0),
                          "everywhere from the first traction point")


PLAN_COLUMNS = ("distance_m", "power_kw")
"""The plan CSV's required columns; ``lift_coast`` (0 or 1) is optional, and so are the
budget columns :data:`BUDGET_COLUMNS`."""
BUDGET_COLUMNS = ("budget", "budget_kj", "skip_saturated", "harvest_spare")
"""The plan CSV's optional budget columns, all three or none: the budget a row's
segments deploy under (an integer from 0, -1 for none), that budget's energy [kJ, at the
rule's release point; the same on every row of the budget], 1 where the plan skips the
segments where the engine alone saturates the rear tyres and 1 where it harvests there the
engine's force the tyres do not take (the last two the same on every row)."""


def read_power_csv(path: Path, distance: np.ndarray) -> DeploymentPlan:
    """A plan CSV with columns ``distance_m,power_kw`` and optionally ``lift_coast``
    (other columns ignored): from each row's distance [m] on until the next row (a step
    function along the lap), the signed power [kW] asked of the machine at the wheels
    (> 0 deploy, < 0 harvest while driving: part-throttle harvesting, then
    super-clipping; ``inf`` / ``-inf`` for as much as allowed) and, with ``lift_coast``
    = 1, a lift-and-coast zone (throttle closed, the machine harvesting). Before the
    first row: 0, no lift.

    Every other cell must be a plain finite decimal number within its range
    (:data:`hybridlap.validation.RANGES` ``["PlanCSV"]``; ``lift_coast`` 0 or 1);
    distances start at >= 0 and increase. Errors name the file, the row, the column and
    the value.
    """
    import csv

    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise input_error(ConfigError, path, "file", str(path),
                          f"cannot be read ({exc.__class__.__name__})") from None
    check_size("plan_rows", text.count("\n") + 1, path, "lines")
    rows = [r for r in csv.reader(line for line in text.lstrip("\ufeff").splitlines()
                                  if line.strip() and not line.lstrip().startswith("#"))]
    if not rows:
        raise input_error(ConfigError, path, "file", str(path), "has no header distance_m,power_kw")
    header = [h.strip() for h in rows[0]]
    columns = {}
    budgets = [c for c in BUDGET_COLUMNS if c in header]
    if budgets and len(budgets) != len(BUDGET_COLUMNS):
        missing = [c for c in BUDGET_COLUMNS if c not in header]
        raise input_error(ConfigError, path, missing[0], "(missing)",
                          f"the budget columns {', '.join(BUDGET_COLUMNS)} go together")
    for col in (PLAN_COLUMNS + (("lift_coast",) if "lift_coast" in header else ())
                + tuple(budgets)):
        if col not in header:
            raise input_error(ConfigError, path, col, "(missing)", "column required")
        columns[col] = header.index(col)
    if len(rows) < 2:
        raise input_error(ConfigError, path, "rows", 0, "needs at least one row of numbers")
    values = {col: np.empty(len(rows) - 1) for col in columns}
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise input_error(ConfigError, path, f"row {k + 2}", ",".join(row),
                              f"has {len(row)} cells, the header {len(header)}")
        for col, j in columns.items():
            cell = row[j].strip()
            if col == "power_kw" and cell in ("inf", "-inf"):
                values[col][k] = float(cell)         # as much as allowed
                continue
            if col in ("lift_coast", "skip_saturated", "harvest_spare"):
                if cell not in ("0", "1"):
                    raise input_error(ConfigError, path, f"row {k + 2}, {col}",
                                      cell or "(empty)", "must be 0 or 1")
                values[col][k] = float(cell)
                continue
            if col == "budget":
                if not (cell.lstrip("-").isdigit() and -1 <= int(cell) < 100000):
                    raise input_error(ConfigError, path, f"row {k + 2}, budget",
                                      cell or "(empty)", "must be an integer from -1 to 99999")
                values[col][k] = float(cell)
                continue
            value = parse_number(row[j])
            problem = ("must be a plain finite decimal number (or inf / -inf for power_kw)"
                       if value is None else range_problem(value, RANGES["PlanCSV"][col]))
            if problem:
                raise input_error(ConfigError, path, f"row {k + 2}, {col}", row[j] or "(empty)",
                                  problem)
            values[col][k] = value
    d = values["distance_m"]
    pw = values["power_kw"]
    if np.any(np.diff(d) <= 0):
        k = int(np.argmax(np.diff(d) <= 0)) + 1
        raise input_error(ConfigError, path, f"row {k + 2}, distance_m", float(d[k]),
                          "distances must increase from row to row")
    idx = np.searchsorted(d, distance[:-1], side="right") - 1
    inside = idx >= 0
    request = np.where(inside, pw[np.clip(idx, 0, None)] * 1e3, 0.0)
    lift = None
    if "lift_coast" in values:
        lc = values["lift_coast"]
        lift = np.where(inside, lc[np.clip(idx, 0, None)], 0).astype(np.int8)
    plan = power_plan(request, f"power request from {Path(path).name}", lift)
    if "budget" in values:
        plan = _budgets_from_rows(path, plan, values, idx, inside)
    return plan


def _budgets_from_rows(path, plan: DeploymentPlan, values: dict, idx: np.ndarray,
                       inside: np.ndarray) -> DeploymentPlan:
    """The plan CSV's budget columns (:data:`BUDGET_COLUMNS`) on ``plan``."""
    ids = values["budget"].astype(np.int64)
    energy = values["budget_kj"] * 1e3
    for name in ("skip_saturated", "harvest_spare"):
        flag = values[name]
        if np.any(flag != flag[0]):
            k = int(np.argmax(flag != flag[0]))
            raise input_error(ConfigError, path, f"row {k + 2}, {name}", int(flag[k]),
                              "must be the same on every row")
    skip = values["skip_saturated"]
    budget = np.zeros(int(ids.max()) + 1 if ids.max() >= 0 else 0)
    seen = np.zeros(budget.size, dtype=bool)
    for k, (b, e) in enumerate(zip(ids, energy)):
        if b < 0:
            continue
        if seen[b] and e != budget[b]:
            raise input_error(ConfigError, path, f"row {k + 2}, budget_kj", e / 1e3,
                              f"budget {b} has {budget[b] / 1e3!r} kJ on an earlier row")
        budget[b], seen[b] = e, True
    zone = np.where(inside, ids[np.clip(idx, 0, None)], -1).astype(np.int64)
    return dataclasses.replace(plan, budget_zone=zone, budget=budget,
                               skip_saturated=bool(skip[0]),
                               harvest_spare=bool(values["harvest_spare"][0]))


def write_plan_csv(plan: DeploymentPlan, distance: np.ndarray, path: Path) -> Path:
    """Write ``plan`` as a plan CSV (:func:`read_power_csv`): a row wherever the request
    or the lift-and-coast flag changes, at the segment's start distance [m] (``distance``,
    the track's N+1 node distances). Reading the file back on the same track and step
    gives the same plan. A plan with zone budgets also gets the budget columns
    (:data:`BUDGET_COLUMNS`); a zone plan's line split is not written (share it first,
    :func:`hybridlap.solver.lap.split_at_line`)."""
    req = np.asarray(plan.request, dtype=float)
    n = req.size
    lift = (np.asarray(plan.lift_coast, dtype=np.int8) if plan.lift_coast.shape[0] == n
            else np.zeros(n, dtype=np.int8))
    zone = np.asarray(plan.budget_zone, dtype=np.int64)
    budgets = plan.budget.size > 0 and bool(np.any(zone >= 0))
    change = np.ones(n, dtype=bool)
    change[1:] = (req[1:] != req[:-1]) | (lift[1:] != lift[:-1]) | (zone[1:] != zone[:-1])
    rows = np.flatnonzero(change)
    df = pd.DataFrame({"distance_m": np.asarray(distance[:n], dtype=float)[rows],
                       "power_kw": req[rows] / 1e3, "lift_coast": lift[rows]})
    if budgets:
        df["budget"] = zone[rows]
        df["budget_kj"] = np.where(zone[rows] >= 0,
                                   np.asarray(plan.budget)[np.clip(zone[rows], 0, None)] / 1e3,
                                   0.0)
        df["skip_saturated"] = int(plan.skip_saturated)
        df["harvest_spare"] = int(plan.harvest_spare)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    df.to_csv(tmp, index=False, float_format="%.17g")
    tmp.replace(path)
    return path


PLAN_FORMS = ("expected longest:N, zones:A,B, shares:A=x,B=y, lto:A=x,B=y, everywhere, none, "
              "a CSV path or a .txt file holding one of these")


def _plan_error(text: str, problem: str = PLAN_FORMS) -> ConfigError:
    return input_error(ConfigError, "option --plan", "plan", text, problem)


def _zone_number(text: str, whole: str) -> int:
    t = text.strip()
    if not t.isdigit() or int(t) < 1:
        raise _plan_error(whole, f"zone {t or '(empty)'!r} must be a whole number >= 1")
    return int(t)


def _plan_zones(text: str, whole: str) -> list[int]:
    numbers = [_zone_number(x, whole) for x in text.split(",")]
    if len(set(numbers)) != len(numbers):
        raise _plan_error(whole, f"a zone is named twice: {numbers}")
    return numbers


def parse_plan(text: str, zones: pd.DataFrame, n: int, distance: np.ndarray,
               lap_energy: float) -> DeploymentPlan:
    """Parse a plan option.

    ``longest:N`` (the N longest traction zones, or all of them if the lap has fewer,
    equal shares; default
    :data:`DEFAULT_PLAN`), ``zones:3,5,8`` (equal shares), ``shares:3=0.5,8=0.5``,
    ``lto:3=0.5,8=0.5`` (shares with the exact LTO's within-zone choice: no
    deployment where the engine alone saturates the tyres), ``everywhere``,
    ``none``, the path of a CSV ``distance_m,power_kw``, or the path of a ``.txt``
    file holding one of the text forms on one line (``hybridlap lto`` writes
    ``plan.txt`` so).

    Strict: N and the zones are whole numbers >= 1 naming existing zones, each once;
    the shares are plain finite numbers in [0, 1] that sum to at most 1.
    """
    if not isinstance(text, str):
        raise _plan_error(repr(text), "must be text: " + PLAN_FORMS)
    t = text.strip()
    if t == "none":
        return no_plan(n)
    if t == "everywhere":
        return everywhere_plan(n)
    head, sep, body = t.partition(":")
    if sep and head in ("longest", "zones", "shares", "lto"):
        if not body.strip():
            raise _plan_error(text, f"{head}: needs " + {"longest": "a count, e.g. longest:3",
                                                          "zones": "zones, e.g. zones:3,7",
                                                          "shares": "shares, e.g. shares:3=0.6,"
                                                                    "7=0.4",
                                                          "lto": "shares, e.g. lto:3=0.6,"
                                                                 "7=0.4"}[head])
        if head == "longest":
            count = body.strip()
            if not count.isdigit() or int(count) < 1:
                raise _plan_error(text, f"the count {count!r} must be a whole number >= 1")
            return longest_zones_plan(zones, n, int(count), lap_energy)
        if head == "zones":
            numbers = _plan_zones(body, text)
            return zone_plan(zones, n, numbers, [1.0 / len(numbers)] * len(numbers), lap_energy)
        numbers, shares = [], []
        for item in body.split(","):
            zone, eq, share = item.partition("=")
            if not eq:
                raise _plan_error(text, f"{item.strip()!r} must be zone=share, e.g. 3=0.5")
            numbers.append(_zone_number(zone, text))
            value = parse_number(share)
            if value is None or not 0.0 <= value <= 1.0:
                raise _plan_error(text, f"the share {share.strip()!r} of zone {zone.strip()} must "
                                        "be a plain number from 0 to 1")
            shares.append(value)
        if len(set(numbers)) != len(numbers):
            raise _plan_error(text, f"a zone is named twice: {numbers}")
        plan = zone_plan(zones, n, numbers, shares, lap_energy)
        if head == "lto":
            # the exact LTO's within-zone choice: nothing where the engine alone
            # saturates the tyres (hybridlap lto writes its plan so, in plan.txt)
            plan = dataclasses.replace(plan, skip_saturated=True,
                                       description="LTO plan, " + plan.description)
        return plan
    path = Path(t)
    if path.suffix.lower() == ".txt":
        if not path.is_file():
            raise _plan_error(text, "no such file")
        try:
            inner = path.read_text(encoding="utf-8").strip()
        except (OSError, UnicodeDecodeError) as exc:
            raise _plan_error(text, f"cannot be read ({exc.__class__.__name__})") from None
        if inner.endswith(".txt") or inner.lower().endswith(".csv") or "\n" in inner:
            raise _plan_error(text, "must hold one plan on one line, e.g. lto:3=0.6,7=0.4")
        return parse_plan(inner, zones, n, distance, lap_energy)
    if path.suffix.lower() == ".csv":
        if not path.is_file():
            raise _plan_error(text, "no such file")
        return read_power_csv(path, distance)
    raise _plan_error(text)
