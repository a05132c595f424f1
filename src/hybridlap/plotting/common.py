"""What every hybridlap figure shares: style, figure set-up, the lap's furniture, saving.

The figures are built without :mod:`matplotlib.pyplot` (see
:mod:`hybridlap.plotting`). A new plot module takes its colours from here,
starts from :func:`new_figure`, marks the lap with :func:`zone_spans`,
:func:`sector_lines` and :func:`distance_axis`, titles itself with
:func:`lap_title` or :func:`optimiser_title`, and is saved with :func:`save`.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from ..units import BSFC_G_PER_KWH, RPM, format_lap_time
from ..vehicle.pack import fuel_flow_table

DPI = 150
"""Resolution of saved figures [dots per inch]."""

TRACTION_COLOUR = "#2ca02c"
BRAKING_COLOUR = "#d62728"
SPEED_COLOUR = "#1f4e9c"
KERS_COLOUR = "#ff7f0e"
HARVEST_COLOUR = "#17becf"
ENGINE_BRAKE_COLOUR = "#9467bd"
FRONT_BRAKE_COLOUR = "#d62728"
REAR_BRAKE_COLOUR = "#f4a582"
SPEED_CMAP = "plasma"
FCO_COLOUR = "#1b7837"
NO_KERS_COLOUR = "0.35"
SOC_COLOUR = "#1b7837"
TYRE_AWARE_COLOUR = "#d95f02"
STRATEGY_COLOURS = {"none": "0.45", "fco": "#2ca02c", "lto": "#ff7f0e"}
"""Colour of each KERS strategy of the race."""


def round_sig(value: float, digits: int) -> float:
    """``value`` rounded to ``digits`` significant digits."""
    if value == 0.0 or not np.isfinite(value):
        return value
    return float(round(value, digits - 1 - int(np.floor(np.log10(abs(value))))))


def new_figure(width: float = 10.0, height: float = 5.0, nrows: int = 1, sharex: bool = True,
               height_ratios: list[float] | None = None) -> tuple[Figure, list]:
    """A pyplot-free figure with ``nrows`` stacked axes, grid on."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    gridspec = {"height_ratios": height_ratios} if height_ratios else None
    axes = fig.subplots(nrows, 1, sharex=sharex, squeeze=False, gridspec_kw=gridspec)[:, 0]
    for ax in axes:
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.set_axisbelow(True)
    return fig, list(axes)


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


def need_kers(lap, name: str) -> None:
    """A ValueError unless ``lap`` has a KERS fitted (the KERS figures' one check)."""
    if not lap.has_kers:
        raise ValueError(f"{name} needs a lap with a KERS fitted")


def lap_title(lap, what: str) -> str:
    """``<what> - <car>, <track>, lap <m:ss.sss>`` (``standing`` for a standing lap)."""
    kind = "standing lap" if lap.standing_start else "lap"
    return f"{what} \u2014 {lap.car.name}, {lap.track.name}, {kind} {format_lap_time(lap.lap_time)}"


def optimiser_title(problem, what: str) -> str:
    """``<what> - <car>, <track>, KERS <layout>, <rules>`` of an FCO or LTO problem."""
    return (f"{what} \u2014 {problem.car_k.name}, {problem.track.name}, KERS "
            f"{problem.layout.name}, {problem.rule_set.name}")


def spans(start: float, end: float, length: float) -> list[tuple[float, float]]:
    """A lap interval as one or two ``(start, end)`` spans; ``end < start`` wraps the line."""
    if end >= start:
        return [(start, end)]
    return [(start, length), (0.0, end)]


def zone_spans(ax, zones, length: float, kinds: Iterable[str] = ("traction", "braking"),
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
            for a, b in spans(float(row.start_distance), float(row.end_distance), length):
                ax.axvspan(a, b, color=colours[kind], alpha=alpha, linewidth=0,
                           label=None if labelled else f"{kind} zone")
                labelled = True


def sector_lines(ax, track, annotate: bool = True) -> None:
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


def distance_axis(ax, track) -> None:
    """The lap's distance [m] as the x axis of ``ax``."""
    ax.set_xlim(0.0, track.length)
    ax.set_xlabel("Distance [m]")


def segment_speed(lap) -> np.ndarray:
    """Mean speed of each segment, ds / dt [m/s], so that power × dt is the work."""
    return lap.track.step / np.asarray(lap.arrays.dt, dtype=float)


def stairs_nodes(values: np.ndarray) -> np.ndarray:
    """Per-segment values extended by their last one, for ``step="post"`` fills on nodes."""
    values = np.asarray(values, dtype=float)
    return np.concatenate((values, values[-1:]))


def energy_point(point: str, into: bool) -> str:
    """Where a rule measures energy, in words: ``at the wheels``, ``into/out of the store``."""
    if point == "store":
        return "into the store" if into else "out of the store"
    return f"at the {point}"


def zones_of(base, track):
    """Traction/braking zones of a flying kernel lap (``LapArrays``), numbered as
    :attr:`hybridlap.LapResult.zones` (:func:`hybridlap.solver.lap.lap_zones`)."""
    from ..solver.lap import lap_zones

    return lap_zones(base, track, periodic=True)


def signed_fill(ax, d: np.ndarray, power_kw: np.ndarray, deploy_label: str,
                harvest_label: str) -> None:
    """KERS power per segment as ``step="post"`` fills: deploying up, harvesting down."""
    p_nodes = stairs_nodes(power_kw)
    ax.fill_between(d, 0.0, np.maximum(p_nodes, 0.0), step="post", color=KERS_COLOUR,
                    alpha=0.85, linewidth=0, label=deploy_label)
    ax.fill_between(d, 0.0, np.minimum(p_nodes, 0.0), step="post", color=HARVEST_COLOUR,
                    alpha=0.85, linewidth=0, label=harvest_label)
    ax.axhline(0.0, color="black", linewidth=0.6)


def rule_power_lines(ax, rules, power_kw: np.ndarray) -> None:
    """Dashed lines at ± the rule power limit [kW] and symmetric y limits around them."""
    limit = float(rules.power_limit_kw)
    for sign in (1.0, -1.0):
        ax.axhline(sign * limit, color="0.3", linestyle="--", linewidth=0.9,
                   label=f"rule limit \u00b1{limit:g} kW at the {rules.power_point}"
                   if sign > 0 else None)
    span = max(limit, float(np.abs(power_kw).max()) if power_kw.size else limit)
    ax.set_ylim(-1.35 * span, 1.35 * span)


def bsfc_map(car) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The car's BSFC on the grid of the kernel's fuel-flow table.

    Computed from the table that the lap kernel integrates
    (:func:`hybridlap.vehicle.pack.fuel_flow_table`) as
    ``BSFC = flow / (T ω) · BSFC_G_PER_KWH`` [g/kWh] where torque and speed are > 0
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
    bsfc[ok] = flow[ok] / power[ok] * BSFC_G_PER_KWH
    return omega / RPM, torque, bsfc


def bsfc_background(fig: Figure, ax, car) -> tuple[float, float, float]:
    """Draw the car's BSFC contours (below full load), the full-load curve and the rev limit.

    The contours come from the kernel's fuel-flow table (see :func:`bsfc_map`).
    Returns ``(rpm_lo, rev_limit, max_full_load_torque)`` for the axis limits.
    """
    rpm, torque, bsfc = bsfc_map(car)
    full_rpm = np.asarray(car.engine.speed_rpm, dtype=float)
    full_tq = np.asarray(car.engine.full_load_torque_nm, dtype=float)
    rev = car.engine.rev_limit_rpm
    fm = car.engine.fuel_map
    # from the table's lowest speed (a Willans line has none: from the launch speed)
    lowest = fm.speed_rpm[0] if fm.kind == "flow-table" else car.engine.launch_rpm
    rpm_lo = float(min(lowest, car.gearbox.downshift_rpm))
    t_max = float(full_tq.max())

    keep_r = (rpm >= rpm_lo) & (rpm <= rev)
    keep_t = torque <= t_max * 1.08
    R, T = np.meshgrid(rpm[keep_r], torque[keep_t], indexing="ij")
    B = bsfc[np.ix_(keep_r, keep_t)].copy()
    B[T > np.interp(R, full_rpm, full_tq) + 1e-9] = np.nan
    finite = B[np.isfinite(B)]
    if finite.size:
        b_min = float(finite.min())
        # iso-BSFC lines at round values, geometrically spaced: dense near the
        # sweet spot, sparse towards part load (where BSFC rises steeply)
        top = min(float(np.nanpercentile(finite, 90)), 3.0 * b_min)
        levels = np.unique([round_sig(b, 2) for b in np.geomspace(b_min * 1.01, top, 12)])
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
    return rpm_lo, rev, t_max
