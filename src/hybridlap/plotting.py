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
  the full-load torque curve (after Fig. 11 of SAE 2008-01-2964).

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
           "format_lap_time", "bsfc_map"]

DPI = 150
"""Resolution of saved figures [dots per inch]."""

MS_TO_KMH = 3.6
"""One m/s in km/h."""

TRACTION_COLOUR = "#2ca02c"
BRAKING_COLOUR = "#d62728"
SPEED_COLOUR = "#1f4e9c"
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
    ax.plot(track.distance, v, color=SPEED_COLOUR, linewidth=1.4, label="speed")
    _sector_lines(ax, track)
    _distance_axis(ax, track)
    ax.set_ylim(0.0, top)
    ax.set_ylabel("Speed [km/h]")
    ax.set_title(_lap_title(lap, "Speed"))
    n_trac = int((lap.zones["kind"] == "traction").sum())
    n_brake = int((lap.zones["kind"] == "braking").sum())
    ax.legend(loc="lower right", ncols=3, fontsize=8, framealpha=0.9,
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
