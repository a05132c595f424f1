"""Report-quality plots of hybridlap results.

Every ``plot_*`` function takes a result and returns a new
:class:`matplotlib.figure.Figure`. The figures are built without
:mod:`matplotlib.pyplot`, so this module touches no global matplotlib state,
needs no display and is safe to use from threads, servers and tests. Save a
figure with :func:`save`, which also releases it.

Lap plots
---------
* :func:`plot_speed` - speed against distance with the traction and braking
  zones shaded (after Fig. 10 of SAE 2008-01-2964) and the sector lines;
* :func:`plot_track_map` - the circuit coloured by speed;
* :func:`plot_gear_rpm` - gear and engine speed against distance;
* :func:`plot_fuel_map` - the engine operating points on the BSFC map with
  the full-load torque curve (after Fig. 11 of SAE 2008-01-2964);
* :func:`plot_state_of_charge` - KERS store state of charge and KERS power
  along the lap (laps with KERS);
* :func:`plot_braking_split` - stacked power of engine braking, KERS
  harvesting and the front and rear friction brakes in the braking zones.

With a KERS fitted, :func:`plot_speed` also shows the lap with the KERS
switched off and marks where the KERS deploys.

Analysis plots
--------------
* :func:`plot_power_flows` - power flows against speed in a maximum braking
  (after Fig. 4 of SAE 2008-01-2964);
* :func:`plot_braking_manoeuvres` - straight-line maximum braking manoeuvres
  against time (after Fig. 5);
* :func:`plot_recoverable` - recoverable braking energy per lap by circuit.

The private helpers (``_new_figure``, ``_zone_spans``, ``_sector_lines``,
``_lap_title``...) are meant to be reused by the plots of later features.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure

from .vehicle import RPM
from .vehicle.pack import fuel_flow_table

__all__ = ["DPI", "plot_speed", "plot_track_map", "plot_gear_rpm", "plot_fuel_map", "save",
           "format_lap_time", "bsfc_map", "plot_state_of_charge", "plot_braking_split",
           "plot_power_flows", "plot_braking_manoeuvres", "plot_recoverable"]

DPI = 150
"""Resolution of saved figures [dots per inch]."""

MS_TO_KMH = 3.6
"""One m/s in km/h."""

TRACTION_COLOUR = "#2ca02c"
BRAKING_COLOUR = "#d62728"
SPEED_COLOUR = "#1f4e9c"
KERS_COLOUR = "#ff7f0e"
HARVEST_COLOUR = "#17becf"
ENGINE_BRAKE_COLOUR = "#9467bd"
FRONT_BRAKE_COLOUR = "#d62728"
REAR_BRAKE_COLOUR = "#f4a582"
SPEED_CMAP = "plasma"


# --------------------------------------------------------------------------- helpers

def format_lap_time(seconds: float) -> str:
    """A duration as ``m:ss.sss`` (for example ``1:31.015``)."""
    if not np.isfinite(seconds):
        return str(seconds)
    millis = int(round(float(seconds) * 1000.0))
    minutes, millis = divmod(millis, 60_000)
    return f"{minutes}:{millis / 1000.0:06.3f}"


def _round_sig(value: float, digits: int) -> float:
    """``value`` rounded to ``digits`` significant digits."""
    if value == 0.0 or not np.isfinite(value):
        return value
    return float(round(value, digits - 1 - int(np.floor(np.log10(abs(value))))))


def _new_figure(width: float = 10.0, height: float = 5.0, nrows: int = 1, sharex: bool = True,
                height_ratios: list[float] | None = None) -> tuple[Figure, list]:
    """A pyplot-free figure with ``nrows`` stacked axes, grid on."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    gridspec = {"height_ratios": height_ratios} if height_ratios else None
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False, gridspec_kw=gridspec)[:, 0]
    for ax in axes:
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.set_axisbelow(True)
    return fig, list(axes)


def _lap_title(lap, what: str) -> str:
    """``<what> - <car>, <track>, lap <m:ss.sss>`` (``standing`` for a standing lap)."""
    kind = "standing lap" if lap.standing_start else "lap"
    return f"{what} \u2014 {lap.car.name}, {lap.track.name}, {kind} {format_lap_time(lap.lap_time)}"


def _spans(start: float, end: float, length: float) -> list[tuple[float, float]]:
    """A lap interval as one or two ``(start, end)`` spans; ``end < start`` wraps the line."""
    if end >= start:
        return [(start, end)]
    return [(start, length), (0.0, end)]


def _zone_spans(ax, zones, length: float, kinds: Iterable[str] = ("traction", "braking"),
                alpha: float = 0.15, label: bool = True) -> None:
    """Shade the traction and/or braking zones of ``zones`` on ``ax`` (x = distance [m]).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    zones : DataFrame
        As :attr:`hybridlap.LapResult.zones` (``kind``, ``start_distance``,
        ``end_distance``; a zone with ``end < start`` runs over the line).
    length : float
        Lap length [m], for zones that run over the line.
    kinds : iterable of str
        Which zone kinds to shade.
    alpha : float
        Opacity of the shading.
    label : bool
        Give the first span of each kind a legend label.
    """
    colours = {"traction": TRACTION_COLOUR, "braking": BRAKING_COLOUR}
    for kind in kinds:
        labelled = not label
        for row in zones[zones["kind"] == kind].itertuples(index=False):
            for a, b in _spans(float(row.start_distance), float(row.end_distance), length):
                ax.axvspan(a, b, color=colours[kind], alpha=alpha, linewidth=0,
                           label=None if labelled else f"{kind} zone")
                labelled = True


def _sector_lines(ax, track, annotate: bool = True) -> None:
    """Dashed vertical lines at the sector ends (not the finish), labels S1, S2..."""
    ends = list(track.sector_ends)
    starts = [0.0] + ends[:-1]
    for end in ends[:-1]:
        ax.axvline(end, color="0.3", linestyle="--", linewidth=0.9)
    if annotate:
        transform = ax.get_xaxis_transform()
        for i, (a, b) in enumerate(zip(starts, ends), start=1):
            ax.text(0.5 * (a + b), 0.985, f"S{i}", transform=transform, ha="center", va="top",
                    fontsize=9, color="0.25", fontweight="bold")


def _distance_axis(ax, track) -> None:
    ax.set_xlim(0.0, track.length)
    ax.set_xlabel("Distance [m]")


def save(fig: Figure, path: str | os.PathLike, dpi: int = DPI) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) and release it.

    Returns
    -------
    pathlib.Path
        The path written.
    """
    path = Path(path)
    try:
        fig.savefig(path, dpi=dpi)
    finally:
        fig.clear()
    return path


# --------------------------------------------------------------------------- lap plots

def plot_speed(lap) -> Figure:
    """Speed against distance with traction/braking zones and sector lines.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    track = lap.track
    v = lap.arrays.speed * MS_TO_KMH
    top = float(v.max()) * 1.1
    fig, (ax,) = _new_figure(11.0, 5.0)
    _zone_spans(ax, lap.zones, track.length, alpha=0.13)
    kers = lap.has_kers and lap.baseline is not None
    ax.plot(track.distance, v, color=SPEED_COLOUR, linewidth=1.4,
            label=f"speed with KERS {lap.setup.layout.name}" if kers else "speed")
    title = _lap_title(lap, "Speed")
    if kers:
        base = lap.baseline.arrays.speed * MS_TO_KMH
        ax.plot(track.distance, base, color="0.35", linewidth=1.0, linestyle="--",
                label=f"KERS off ({format_lap_time(lap.baseline.lap_time)})")
        deploy = np.asarray(lap.kers.kers_force) > 0.0
        on_node = np.concatenate((deploy, [False])) | np.concatenate(([False], deploy))
        ax.plot(track.distance, np.where(on_node, v, np.nan), color=KERS_COLOUR,
                linewidth=3.2, alpha=0.85, solid_capstyle="butt", label="KERS deploying")
        gain = lap.baseline.lap_time - lap.lap_time
        title += f" (KERS {lap.setup.layout.name}: {gain:+.3f} s vs KERS off)"
        top = max(top, float(base.max()) * 1.1)
    _sector_lines(ax, track)
    _distance_axis(ax, track)
    ax.set_ylim(0.0, top)
    ax.set_ylabel("Speed [km/h]")
    ax.set_title(title)
    n_trac = int((lap.zones["kind"] == "traction").sum())
    n_brake = int((lap.zones["kind"] == "braking").sum())
    ax.legend(loc="lower right", ncols=5 if kers else 3, fontsize=8, framealpha=0.9,
              title=f"{n_trac} traction / {n_brake} braking zones", title_fontsize=8)
    return fig


def plot_track_map(lap) -> Figure:
    """Plan view of the circuit coloured by speed, with the start line and sectors.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    track = lap.track
    x, y = np.asarray(track.x), np.asarray(track.y)
    v = lap.arrays.speed * MS_TO_KMH
    # size the figure to the circuit's shape, colourbar on the right
    aspect = float(np.clip(np.ptp(y) / max(np.ptp(x), 1e-9), 0.35, 1.6))
    fig, (ax,) = _new_figure(9.0, 1.6 + 7.2 * aspect)
    points = np.column_stack((x, y))
    segments = np.stack((points[:-1], points[1:]), axis=1)
    v_lo, v_hi = float(v.min()), float(v.max())
    if v_hi - v_lo < 10.0:  # (nearly) constant speed: keep a readable colour scale
        v_lo, v_hi = 0.5 * (v_lo + v_hi) - 5.0, 0.5 * (v_lo + v_hi) + 5.0
    norm = Normalize(v_lo, v_hi)
    line = LineCollection(segments, cmap=SPEED_CMAP, norm=norm, linewidths=3.5,
                          capstyle="round", joinstyle="round")
    line.set_array(0.5 * (v[1:] + v[:-1]))
    ax.add_collection(line)
    cbar = fig.colorbar(line, ax=ax, shrink=0.85, pad=0.02)
    cbar.set_label("Speed [km/h]")

    span = max(np.ptp(x), np.ptp(y), 1.0)
    # start/finish line across the track, and the direction of travel
    dx, dy = x[1] - x[0], y[1] - y[0]
    norm_len = np.hypot(dx, dy) or 1.0
    tx, ty = dx / norm_len, dy / norm_len
    half = 0.03 * span
    ax.plot([x[0] - ty * half, x[0] + ty * half], [y[0] + tx * half, y[0] - tx * half],
            color="black", linewidth=3.0, solid_capstyle="butt", zorder=4,
            label="start/finish")
    ax.annotate("", xy=(x[0] + tx * 2.5 * half, y[0] + ty * 2.5 * half), xytext=(x[0], y[0]),
                arrowprops={"arrowstyle": "-|>", "color": "black", "linewidth": 1.2}, zorder=5)
    # sector ends
    ends = np.asarray(track.sector_ends[:-1], dtype=float)
    if ends.size:
        sx = np.interp(ends, track.distance, x)
        sy = np.interp(ends, track.distance, y)
        ax.scatter(sx, sy, s=40, marker="D", color="white", edgecolor="black", zorder=5,
                   label="sector end")
        for i, (px, py) in enumerate(zip(sx, sy), start=1):
            ax.annotate(f"S{i}|S{i + 1}", (px, py), xytext=(6, 6), textcoords="offset points",
                        fontsize=8, color="0.2")

    ax.margins(0.06)
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(_lap_title(lap, "Track map"))
    fig.legend(loc="outside lower center", ncols=2, fontsize=8, frameon=False)
    return fig


def plot_gear_rpm(lap) -> Figure:
    """Gear (top) and engine speed (bottom) against distance, shared distance axis.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    track, car = lap.track, lap.car
    ch = lap.channels
    d = np.asarray(track.distance)
    gear = np.asarray(ch["gear"])
    rpm = np.asarray(ch["engine_speed"]) / RPM
    fig, (ax_g, ax_r) = _new_figure(11.0, 6.0, nrows=2, height_ratios=[1.0, 1.6])
    # gear holds over each segment: a step plot from node to node
    ax_g.stairs(gear, d, baseline=None, color="#6a3d9a", linewidth=1.4)
    n_gears = len(car.gearbox.ratios)
    ax_g.set_ylim(0.5, n_gears + 0.5)
    ax_g.set_yticks(range(1, n_gears + 1))
    ax_g.set_ylabel("Gear [-]")
    _sector_lines(ax_g, track)
    _zone_spans(ax_g, lap.zones, track.length, kinds=("braking",), alpha=0.12, label=False)
    ax_g.set_title(_lap_title(lap, "Gear and engine speed"))

    ax_r.stairs(rpm, d, baseline=None, color="#e66101", linewidth=1.2, label="engine speed")
    ax_r.axhline(car.engine.rev_limit_rpm, color="black", linestyle="-", linewidth=0.9,
                 label=f"rev limit {car.engine.rev_limit_rpm:,.0f} rpm")
    ax_r.axhline(car.gearbox.upshift_rpm, color="0.4", linestyle="--", linewidth=0.9,
                 label="upshift")
    ax_r.axhline(car.gearbox.downshift_rpm, color="0.4", linestyle=":", linewidth=0.9,
                 label="downshift")
    _sector_lines(ax_r, track, annotate=False)
    _zone_spans(ax_r, lap.zones, track.length, kinds=("braking",), alpha=0.12)
    low = min(float(rpm.min()), car.gearbox.downshift_rpm)
    ax_r.set_ylim(max(0.0, low - 1500.0), car.engine.rev_limit_rpm + 1200.0)
    ax_r.set_ylabel("Engine speed [rpm]")
    ax_r.legend(loc="lower right", ncols=5, fontsize=8, framealpha=0.9)
    _distance_axis(ax_r, track)
    return fig


def bsfc_map(car) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The car's BSFC on the grid of the kernel's fuel-flow table.

    Computed from the table that the lap kernel integrates
    (:func:`hybridlap.vehicle.pack.fuel_flow_table`) as
    ``BSFC = flow / (T ω) · 3.6e9`` [g/kWh] where torque and speed are > 0
    (NaN elsewhere), so the plot shows what the simulation uses.

    Returns
    -------
    rpm : ndarray, shape (n_speed,)
        Engine speed grid [rpm].
    torque : ndarray, shape (n_torque,)
        Torque grid [N·m].
    bsfc : ndarray, shape (n_speed, n_torque)
        [g/kWh].
    """
    flow, w0, dw, t0, dt = fuel_flow_table(car)
    omega = w0 + dw * np.arange(flow.shape[0])
    torque = t0 + dt * np.arange(flow.shape[1])
    power = omega[:, None] * torque[None, :]
    bsfc = np.full(flow.shape, np.nan)
    ok = power > 0.0
    bsfc[ok] = flow[ok] / power[ok] * 3.6e9
    return omega / RPM, torque, bsfc


def plot_fuel_map(lap) -> Figure:
    """Engine operating points on the BSFC map with the full-load torque curve.

    The BSFC contours come from the kernel's fuel-flow table (see
    :func:`bsfc_map`) and are drawn below the full-load curve only. Each
    segment of the lap with positive engine torque gives one operating point.

    Parameters
    ----------
    lap : hybridlap.LapResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    car = lap.car
    rpm, torque, bsfc = bsfc_map(car)
    full_rpm = np.asarray(car.engine.speed_rpm, dtype=float)
    full_tq = np.asarray(car.engine.full_load_torque_nm, dtype=float)
    rev = car.engine.rev_limit_rpm
    rpm_lo = float(min(car.engine.fuel_map.speed_rpm[0], car.gearbox.downshift_rpm))
    t_max = float(full_tq.max())

    keep_r = (rpm >= rpm_lo) & (rpm <= rev)
    keep_t = torque <= t_max * 1.08
    R, T = np.meshgrid(rpm[keep_r], torque[keep_t], indexing="ij")
    B = bsfc[np.ix_(keep_r, keep_t)].copy()
    B[T > np.interp(R, full_rpm, full_tq) + 1e-9] = np.nan
    finite = B[np.isfinite(B)]

    fig, (ax,) = _new_figure(9.5, 6.5)
    if finite.size:
        b_min = float(finite.min())
        # iso-BSFC lines at round values, geometrically spaced: dense near the
        # sweet spot, sparse towards part load (where BSFC rises steeply)
        top = min(float(np.nanpercentile(finite, 90)), 3.0 * b_min)
        levels = np.unique([_round_sig(b, 2) for b in np.geomspace(b_min * 1.01, top, 12)])
        levels = levels[(levels > b_min) & (levels <= top * 1.05)]
        fill_levels = np.concatenate(([np.floor(b_min)], levels))
        filled = ax.contourf(R, T, B, levels=fill_levels, cmap="viridis_r", alpha=0.6,
                             extend="max")
        lines = ax.contour(R, T, B, levels=levels, colors="0.2", linewidths=0.6)
        ax.clabel(lines, fmt="%.0f", fontsize=7, inline=True)
        cbar = fig.colorbar(filled, ax=ax, pad=0.02)
        cbar.set_label("BSFC [g/kWh]")

    ax.plot(full_rpm, full_tq, color="black", linewidth=2.0, label="full-load torque")
    ax.axvline(rev, color="black", linestyle="--", linewidth=0.9, label="rev limit")

    ch = lap.channels
    w = np.asarray(ch["engine_speed"]) / RPM
    tq = np.asarray(ch["engine_torque"])
    on = tq > 0.0
    ax.scatter(w[on], tq[on], s=6, color=BRAKING_COLOUR, alpha=0.35, linewidths=0,
               label=f"operating points ({int(on.sum())} segments with torque > 0)", zorder=3)

    ax.set_xlim(rpm_lo, rev + 500.0)
    ax.set_ylim(0.0, t_max * 1.12)
    ax.set_xlabel("Engine speed [rpm]")
    ax.set_ylabel("Engine torque [N\u00b7m]")
    ax.set_title(_lap_title(lap, "Engine operating points on the fuel map"))
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    return fig


# --------------------------------------------------------------------------- KERS lap plots

def _segment_speed(lap) -> np.ndarray:
    """Mean speed of each segment, ds / dt [m/s], so that power × dt is the work."""
    return lap.track.step / np.asarray(lap.arrays.dt, dtype=float)


def _stairs_nodes(values: np.ndarray) -> np.ndarray:
    """Per-segment values extended by their last one, for ``step="post"`` fills on nodes."""
    values = np.asarray(values, dtype=float)
    return np.concatenate((values, values[-1:]))


def _point(point: str, into: bool) -> str:
    """Where a rule measures energy, in words: ``at the wheels``, ``into/out of the store``."""
    if point == "store":
        return "into the store" if into else "out of the store"
    return f"at the {point}"


def plot_state_of_charge(lap) -> Figure:
    """KERS store state of charge (top) and KERS power at the wheels (bottom) along the lap.

    Traction and braking zones are shaded; deployment is positive power,
    harvesting negative; the dashed lines are the rule power limit.

    Parameters
    ----------
    lap : hybridlap.LapResult
        A lap with a KERS fitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not lap.has_kers:
        raise ValueError("plot_state_of_charge needs a lap with a KERS fitted")
    track, setup, k = lap.track, lap.setup, lap.kers
    d = np.asarray(track.distance)
    soc = np.asarray(lap.state_of_charge) * 100.0
    power = np.asarray(k.kers_force) * _segment_speed(lap) / 1e3
    fig, (ax_s, ax_p) = _new_figure(11.0, 6.5, nrows=2, height_ratios=[1.0, 1.2])

    _zone_spans(ax_s, lap.zones, track.length, alpha=0.12)
    ax_s.plot(d, soc, color="#1b7837", linewidth=1.5, label="state of charge")
    ax_s.set_ylim(-5.0, 105.0)
    ax_s.set_ylabel("State of charge [%]")
    usable = setup.arrays.usable_energy / 1e3
    ax_s.set_title(_lap_title(lap, f"KERS {setup.layout.name} under {setup.rules.name}"))
    ax_s.annotate(f"start {soc[0]:.1f} %", (d[0], soc[0]), xytext=(6, -12),
                  textcoords="offset points", fontsize=8, color="0.2")
    ax_s.annotate(f"end {soc[-1]:.1f} %", (d[-1], soc[-1]), xytext=(-6, -12),
                  textcoords="offset points", fontsize=8, color="0.2", ha="right")
    _sector_lines(ax_s, track)
    ax_s.legend(loc="lower left", ncols=3, fontsize=8, framealpha=0.9,
                title=f"usable store {usable:.0f} kJ; plan: {setup.plan.description}",
                title_fontsize=8)

    _zone_spans(ax_p, lap.zones, track.length, alpha=0.12, label=False)
    p_nodes = _stairs_nodes(power)
    ax_p.fill_between(d, 0.0, np.maximum(p_nodes, 0.0), step="post", color=KERS_COLOUR,
                      alpha=0.85, linewidth=0, label=f"deploying ({k.released / 1e3:.0f} kJ "
                      f"released {_point(setup.rules.release_point, False)})")
    ax_p.fill_between(d, 0.0, np.minimum(p_nodes, 0.0), step="post", color=HARVEST_COLOUR,
                      alpha=0.85, linewidth=0, label=f"harvesting ({k.recovered / 1e3:.0f} kJ "
                      f"recovered {_point(setup.rules.recovery_point, True)})")
    limit = setup.rules.power_limit_kw
    for sign in (1.0, -1.0):
        ax_p.axhline(sign * limit, color="0.3", linestyle="--", linewidth=0.9,
                     label=f"rule limit \u00b1{limit:g} kW at the {setup.rules.power_point}"
                     if sign > 0 else None)
    ax_p.axhline(0.0, color="black", linewidth=0.6)
    span = max(limit, float(np.abs(power).max()) if power.size else limit)
    ax_p.set_ylim(-1.3 * span, 1.3 * span)
    ax_p.set_ylabel("KERS power at the wheels [kW]")
    _sector_lines(ax_p, track, annotate=False)
    ax_p.legend(loc="lower right", ncols=3, fontsize=8, framealpha=0.9)
    _distance_axis(ax_p, track)
    return fig


def _braking_powers(lap) -> dict[str, np.ndarray]:
    """Per-segment power [kW] of engine braking, KERS harvesting and each friction brake."""
    b = lap.braking
    v = _segment_speed(lap)
    return {
        "engine braking": np.asarray(b.engine_brake_force) * v / 1e3,
        "KERS harvesting": np.maximum(-np.asarray(b.kers_force), 0.0) * v / 1e3,
        "front friction brakes": np.asarray(b.friction_front) * v / 1e3,
        "rear friction brakes": np.asarray(b.friction_rear) * v / 1e3,
    }


_SPLIT_COLOURS = {"engine braking": ENGINE_BRAKE_COLOUR, "KERS harvesting": HARVEST_COLOUR,
                  "front friction brakes": FRONT_BRAKE_COLOUR,
                  "rear friction brakes": REAR_BRAKE_COLOUR}


def _stack(ax, x: np.ndarray, layers: dict[str, np.ndarray], label: bool = True) -> None:
    """Stacked ``step="post"`` fills of per-segment layers on node positions ``x``."""
    lower = np.zeros(x.size)
    for name, values in layers.items():
        upper = lower + _stairs_nodes(values)
        ax.fill_between(x, lower, upper, step="post", color=_SPLIT_COLOURS[name], linewidth=0,
                        alpha=0.9, label=name if label else None)
        lower = upper


def plot_braking_split(lap, zooms: int = 4) -> Figure:
    """Stacked braking power of each part of the braking system along the lap.

    Top: the whole lap (power is zero outside the braking zones, which are
    shaded). Bottom: the ``zooms`` braking zones with the most braking
    energy, against distance into the zone, with their energy split.

    Parameters
    ----------
    lap : hybridlap.LapResult
        Any lap; with a KERS fitted the harvesting share appears.
    zooms : int
        Number of braking zones to show in detail.

    Returns
    -------
    matplotlib.figure.Figure
    """
    track = lap.track
    n = track.n_segments
    d = np.asarray(track.distance)
    layers = _braking_powers(lap)
    if not lap.has_kers:
        layers.pop("KERS harvesting")
    dt = np.asarray(lap.arrays.dt)
    total = sum(layers.values())
    zones = lap.zones[lap.zones["kind"] == "braking"].reset_index(drop=True)
    energies = []
    for z in zones.itertuples(index=False):
        s, e = int(z.start_index), int(z.end_index)
        idx = np.arange(s, e) if e > s else np.concatenate((np.arange(s, n), np.arange(0, e)))
        energies.append((float((total[idx] * dt[idx]).sum()), idx, z))
    energies.sort(key=lambda item: -item[0])
    shown = energies[:max(0, zooms)]
    shown.sort(key=lambda item: int(item[1][0]))

    fig = Figure(figsize=(12.0, 7.5), dpi=DPI, layout="constrained")
    ncols = max(len(shown), 1)
    grid = fig.add_gridspec(2, ncols, height_ratios=[1.0, 1.0])
    ax = fig.add_subplot(grid[0, :])
    ax.grid(True, linewidth=0.5, alpha=0.5)
    ax.set_axisbelow(True)
    _zone_spans(ax, lap.zones, track.length, kinds=("braking",), alpha=0.10, label=False)
    _stack(ax, d, layers)
    _sector_lines(ax, track)
    _distance_axis(ax, track)
    top = float(total.max()) if total.size else 1.0
    ax.set_ylim(0.0, 1.12 * max(top, 1.0))
    ax.set_ylabel("Braking power [kW]")
    e_parts = {name: float((vals * dt).sum()) for name, vals in layers.items()}
    e_total = sum(e_parts.values())
    ax.set_title(_lap_title(lap, "Braking split"))
    fig.legend(*ax.get_legend_handles_labels(), loc="outside lower center", ncols=len(layers),
               fontsize=8, frameon=False,
               title=f"{len(zones)} braking zones, {e_total:,.0f} kJ at the tyres per lap: "
               + ", ".join(f"{name} {e / e_total:.1%}" if e_total > 0 else name
                           for name, e in e_parts.items()), title_fontsize=8)

    if not shown:
        ax_empty = fig.add_subplot(grid[1, 0])
        ax_empty.text(0.5, 0.5, "no braking zones on this lap", ha="center", va="center",
                      transform=ax_empty.transAxes)
        ax_empty.set_axis_off()
        return fig
    first = None
    for col, (energy, idx, z) in enumerate(shown):
        sub = fig.add_subplot(grid[1, col], sharey=first)
        first = first or sub
        sub.grid(True, linewidth=0.5, alpha=0.5)
        sub.set_axisbelow(True)
        x = np.arange(idx.size + 1) * track.step
        _stack(sub, x, {name: vals[idx] for name, vals in layers.items()}, label=False)
        sub.set_xlim(0.0, x[-1])
        sub.set_xlabel("Distance into the zone [m]")
        if col == 0:
            sub.set_ylabel("Braking power [kW]")
        sub.set_title(f"at {float(z.start_distance):,.0f} m: "
                      f"{float(z.entry_speed) * MS_TO_KMH:.0f}\u2192"
                      f"{float(z.exit_speed) * MS_TO_KMH:.0f} km/h\n{energy:,.0f} kJ in "
                      f"{float(dt[idx].sum()):.2f} s", fontsize=9)
    return fig


# --------------------------------------------------------------------------- analysis plots

def plot_power_flows(flows, title: str = "", compare: dict | None = None) -> Figure:
    """Power flows against speed in a straight-line maximum braking (after Fig. 4).

    Parameters
    ----------
    flows : DataFrame
        From :func:`hybridlap.analysis.power_flows.power_flows`.
    title : str
        What the flows are for (car, KERS, rules, μ).
    compare : dict, optional
        ``{label: DataFrame}`` of other flows whose tyre braking limit is drawn
        dashed (for example the same car at another μ).

    Returns
    -------
    matplotlib.figure.Figure
    """
    v = flows["speed_kmh"].to_numpy()
    curves = [
        ("max_braking_power_w", "max. tyre braking power \u03bcNv, Eq. (4)", "black", "-", 2.0),
        ("friction_brake_power_w", "friction brakes, Eq. (5)", FRONT_BRAKE_COLOUR, "-", 1.6),
        ("drag_power_w", "aerodynamic drag, Eq. (1)", SPEED_COLOUR, "-", 1.6),
        ("engine_braking_power_w", "engine braking (downshifting gear by gear)", ENGINE_BRAKE_COLOUR, "-", 1.6),
        ("kers_power_limit_w", "KERS limit at the wheels (rule, machine)", HARVEST_COLOUR, "-",
         2.2),
        ("kers_machine_power_w", "KERS machine limit alone", HARVEST_COLOUR, ":", 1.2),
        ("rolling_power_w", "rolling resistance, Eq. (2)", TRACTION_COLOUR, "-", 1.6),
    ]
    fig = Figure(figsize=(12.0, 5.6), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    for k, ax in enumerate(axes):
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.set_axisbelow(True)
        for col, label, colour, style, width in curves:
            # overview: everything but the machine's own limit; detail: the small flows only
            if (k == 0 and col == "kers_machine_power_w") or (
                    k == 1 and col in ("max_braking_power_w", "friction_brake_power_w")):
                continue
            ax.plot(v, flows[col].to_numpy() / 1e3, color=colour, linestyle=style,
                    linewidth=width, label=label)
        for name, other in (compare or {}).items() if k == 0 else ():
            ax.plot(other["speed_kmh"], other["max_braking_power_w"] / 1e3, color="black",
                    linestyle="--", linewidth=1.2, label=f"max. tyre braking power, {name}")
        ax.set_xlabel("Speed [km/h]")
        ax.set_xlim(0.0, float(v.max()))
    axes[0].set_ylabel("Power [kW]")
    axes[0].set_ylim(0.0, None)
    axes[0].set_title("Power flows in a maximum braking", fontsize=10)
    axes[0].legend(loc="upper left", fontsize=8, framealpha=0.9)
    zoom = 1.25 * max(float(flows["kers_power_limit_w"].max()),
                      float(flows["engine_braking_power_w"].max()), 1.0) / 1e3
    zoom = max(zoom, 250.0)
    axes[1].set_ylim(0.0, zoom)
    axes[1].set_title(f"Detail below {zoom:.0f} kW: resistances, engine braking and KERS",
                      fontsize=10)
    axes[1].legend(loc="upper left", fontsize=8, framealpha=0.9)
    fig.suptitle("Power flows against speed, straight-line maximum braking (after Fig. 4 of "
                 "SAE 2008-01-2964)" + (f"\n{title}" if title else ""), fontsize=11)
    return fig


_MU_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd"]


def plot_braking_manoeuvres(manoeuvres, title: str = "") -> Figure:
    """Straight-line maximum braking manoeuvres against time (after Fig. 5).

    Three panels sharing the time axis: speed, tyre braking force (solid) with
    the friction-brake share (dashed), and KERS harvesting power; each
    manoeuvre is annotated with its duration, distance and recovered energy.

    Parameters
    ----------
    manoeuvres : list of hybridlap.analysis.power_flows.BrakingManoeuvre
    title : str
        What the manoeuvres are for (car, KERS, rules).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, (ax_v, ax_f, ax_p) = _new_figure(10.0, 8.5, nrows=3, height_ratios=[1.0, 1.2, 1.0])
    t_max = 0.0
    for i, m in enumerate(manoeuvres):
        c = _MU_COLOURS[i % len(_MU_COLOURS)]
        h = m.history
        t = np.concatenate((h["time_s"].to_numpy(), [m.duration]))
        v = np.concatenate((h["speed_mps"].to_numpy(), [m.v_end])) * MS_TO_KMH
        t_max = max(t_max, m.duration)
        ax_v.plot(t, v, color=c, linewidth=1.6, label=f"\u03bc = {m.mu:.2f}")
        fb = _stairs_nodes(h["brake_force_n"].to_numpy()) / 1e3
        fr = _stairs_nodes((h["friction_brake_front_n"] + h["friction_brake_rear_n"]).to_numpy())
        ax_f.step(t, fb, where="post", color=c, linewidth=1.6,
                  label=f"\u03bc = {m.mu:.2f}: tyre braking force (mean {m.mean_brake_force / 1e3:.1f} kN)")
        ax_f.step(t, fr / 1e3, where="post", color=c, linewidth=1.1, linestyle="--",
                  label=f"\u03bc = {m.mu:.2f}: friction brakes")
        pk = _stairs_nodes(h["kers_power_w"].to_numpy()) / 1e3
        ax_p.fill_between(t, 0.0, pk, step="post", color=c, alpha=0.18, linewidth=0)
        ax_p.step(t, pk, where="post", color=c, linewidth=1.6,
                  label=f"\u03bc = {m.mu:.2f}: {m.duration:.2f} s, {m.distance:.1f} m, "
                  f"{m.kers_work / 1e3:.1f} kJ at the wheels, {m.stored / 1e3:.1f} kJ stored")
        for ax in (ax_v, ax_f, ax_p):
            ax.axvline(m.duration, color=c, linestyle=":", linewidth=1.0)
        ax_v.annotate(f"{m.duration:.2f} s, {m.distance:.0f} m", (m.duration, m.v_end * MS_TO_KMH),
                      xytext=(-4, -16), textcoords="offset points", color=c, fontsize=9,
                      fontweight="bold", ha="right")
    ax_v.set_ylabel("Speed [km/h]")
    ax_v.set_ylim(0.0, None)
    ax_v.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax_f.set_ylabel("Braking force [kN]")
    ax_f.set_ylim(0.0, None)
    ax_f.legend(loc="upper right", fontsize=8, framealpha=0.9, ncols=2)
    ax_p.set_ylabel("KERS power [kW]")
    top = max((float(m.history["kers_power_w"].max()) for m in manoeuvres), default=1.0)
    ax_p.set_ylim(0.0, 1.6 * max(top / 1e3, 1.0))
    ax_p.legend(loc="upper right", fontsize=8, framealpha=0.9,
                title="duration, distance, energy recovered", title_fontsize=8)
    ax_p.set_xlabel("Time [s]")
    ax_p.set_xlim(0.0, 1.05 * t_max if t_max > 0 else 1.0)
    if manoeuvres:
        m0 = manoeuvres[0]
        what = (f"{m0.v_start * MS_TO_KMH:.0f}\u2192{m0.v_end * MS_TO_KMH:.0f} km/h")
        ax_v.set_title(f"Straight-line maximum braking {what} (after Fig. 5 of SAE 2008-01-2964)"
                       + (f"\n{title}" if title else ""), fontsize=10)
    return fig


def plot_recoverable(table, release_limit_kj: float = 400.0, power_limit_kw: float = 60.0,
                     title: str = "") -> Figure:
    """Recoverable braking energy per lap by circuit, with the release limit line.

    Parameters
    ----------
    table : DataFrame
        One row per circuit with ``circuit``, ``recoverable_wheels_kj``,
        ``braking_energy_kj`` and optionally ``recoverable_store_kj``.
    release_limit_kj : float
        The rules' release limit per lap [kJ], drawn as a line.
    power_limit_kw : float
        The harvesting power limit used [kW], for the labels.
    title : str
        Car, KERS and rules.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = table.sort_values("recoverable_wheels_kj").reset_index(drop=True)
    y = np.arange(len(t))
    fig = Figure(figsize=(12.0, 1.6 + 0.32 * max(len(t), 3)), dpi=DPI, layout="constrained")
    ax, ax_b = fig.subplots(1, 2, sharey=True, width_ratios=[1.5, 1.0])
    for a in (ax, ax_b):
        a.grid(True, axis="x", linewidth=0.5, alpha=0.5)
        a.set_axisbelow(True)
    rec = t["recoverable_wheels_kj"].to_numpy()
    above = rec > release_limit_kj
    for mask, colour, where in ((above, HARVEST_COLOUR, "above"), (~above, "#9ecae1", "below")):
        if mask.any():
            ax.barh(y[mask], rec[mask], color=colour, height=0.7,
                    label=f"recoverable at the wheels at {power_limit_kw:g} kW, {where} the limit")
    if "recoverable_store_kj" in t and t["recoverable_store_kj"].notna().all():
        ax.barh(y, t["recoverable_store_kj"].to_numpy(), color="#08519c", height=0.32,
                label="of which into the store")
    ax.axvline(release_limit_kj, color="black", linestyle="--", linewidth=1.3,
               label=f"release limit {release_limit_kj:g} kJ per lap")
    for yi, value in zip(y, rec):
        ax.text(value + 4.0, yi, f"{value:.0f}", va="center", fontsize=7, color="0.2")
    ax.set_yticks(y, t["circuit"].tolist())
    ax.set_xlabel("Energy per lap [kJ]")
    ax.set_xlim(0.0, 1.15 * max(float(rec.max()) if rec.size else 0.0, release_limit_kj))
    ax.set_title(f"Recoverable braking energy ({int(above.sum())} of {len(t)} circuits above "
                 f"{release_limit_kj:g} kJ)", fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
    ax_b.barh(y, t["braking_energy_kj"].to_numpy(), color="0.6", height=0.7,
              label="tyre braking energy (no power limit)")
    ax_b.set_xlabel("Energy per lap [kJ]")
    ax_b.set_title("Total braking energy at the tyres", fontsize=10)
    ax_b.legend(loc="lower right", fontsize=8, framealpha=0.9)
    fig.suptitle("Braking energy per lap that a KERS could recover"
                 + (f" \u2014 {title}" if title else ""), fontsize=11)
    return fig
