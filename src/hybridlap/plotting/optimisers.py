"""The optimisers' figures: the FCO (Figs. 11-12), the LTO (Chart 1), the FCO grid study
(Fig. 8) and the KERS deployment studies (Figs. 13-16)."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from ..units import MS_TO_KMH, RPM, format_lap_time, fuel_litres
from ..zone_numbering import zone_segments
from .common import (BRAKING_COLOUR, DPI, FCO_COLOUR, KERS_COLOUR, NO_KERS_COLOUR, SOC_COLOUR,
                     SPEED_COLOUR, TYRE_AWARE_COLOUR, bsfc_background, distance_axis,
                     energy_point, new_figure, optimiser_title, rule_power_lines, sector_lines,
                     signed_fill, stairs_nodes, zone_spans, zones_of)

__all__ = ["plot_fco_fuel", "plot_fco_operating_points", "plot_lto", "plot_fco_grid",
           "plot_activation_study", "plot_power_rate_study", "plot_initial_speed_study",
           "plot_gradient_study", "plot_zone_study", "traction_zones_by_length",
           "longest_traction_zone"]


FCO_SMOOTHING_M = 50.0
"""Length of the moving average of the fuel consumption traces of Fig. 12 [m]."""


def _moving_average(values: np.ndarray, weights: np.ndarray, window: int) -> np.ndarray:
    """Weighted periodic moving average over ``window`` segments (a lap is a loop)."""
    if window <= 1:
        return values
    kernel = np.ones(window)
    pad = window // 2
    v = np.concatenate((values[-pad:], values, values[:window - pad - 1]))
    w = np.concatenate((weights[-pad:], weights, weights[:window - pad - 1]))
    return np.convolve(v * w, kernel, "valid") / np.convolve(w, kernel, "valid")


def plot_fco_fuel(result) -> Figure:
    """Fuel consumption along the lap without KERS and with the least-fuel KERS use
    (after Fig. 12 of SAE 2008-01-2964), the fuel saved along the lap, and the KERS
    power and the store's state of charge.

    The consumption [l/100 km] is averaged over :data:`FCO_SMOOTHING_M` (weighted by
    the segments' time, so that it is the fuel over the distance), which removes the
    spikes of the gear shifts; without KERS it is the thick grey line, with KERS the
    green one on top, and the gap between them, the fuel KERS saves, is filled in
    orange. The middle panel is the saving summed from the line [g], which ends at
    the lap's saving.

    Parameters
    ----------
    result : hybridlap.optimisers.fco.FCOResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = result.problem
    track = p.track
    ch = result.channels
    n = track.n_segments
    d = np.asarray(track.distance)
    zones = zones_of(p.base, track)
    fig, (ax_f, ax_c, ax_p) = new_figure(11.5, 8.6, nrows=3, height_ratios=[1.5, 0.8, 1.0])
    dt = np.asarray(p.base.dt, dtype=float)
    window = max(1, int(round(FCO_SMOOTHING_M / track.step)))
    raw_no = ch["fuel_l_per_100km_no_kers"].to_numpy()
    raw_fco = ch["fuel_l_per_100km_fco"].to_numpy()
    no_k = stairs_nodes(_moving_average(raw_no, dt, window))
    fco = stairs_nodes(_moving_average(raw_fco, dt, window))
    fuel_l = (fuel_litres(result.fuel_no_kers), fuel_litres(result.fuel_fco))
    zone_spans(ax_f, zones, track.length, kinds=("braking",), alpha=0.10)
    ax_f.fill_between(d, fco, no_k, where=fco < no_k - 1e-9, step="post", color=KERS_COLOUR,
                      alpha=0.75, linewidth=0, label="fuel saved by KERS")
    ax_f.step(d, no_k, where="post", color="0.45", linewidth=2.4,
              label=f"without KERS ({result.fuel_no_kers:.3f} kg, {fuel_l[0]:.2f} L per lap)")
    ax_f.step(d, fco, where="post", color=FCO_COLOUR, linewidth=1.2,
              label=f"with KERS, least fuel ({result.fuel_fco:.3f} kg, {fuel_l[1]:.2f} L)")
    top = float(np.nanmax(no_k[:n])) if n else 1.0
    ax_f.set_ylim(0.0, 1.12 * max(top, 1.0))
    ax_f.set_ylabel(f"Fuel consumption [l/100 km]\n({FCO_SMOOTHING_M:g} m average)")
    sector_lines(ax_f, track)
    ax_f.legend(loc="upper right", ncols=2, fontsize=8, framealpha=0.9)
    ax_f.set_title(optimiser_title(p, "Fuel consumption optimisation (after Fig. 12)")
                   + f"\nsame speed profile, lap {format_lap_time(result.lap_time)}: fuel "
                   f"{result.fuel_no_kers:.3f} \u2192 {result.fuel_fco:.3f} kg per lap, "
                   f"saving {result.saving_pct:.2f} %", fontsize=10)

    saved = (ch["fuel_mass_flow_no_kers"].to_numpy() - ch["fuel_mass_flow_fco"].to_numpy()) * dt
    cum = np.concatenate(([0.0], np.cumsum(saved))) * 1e3
    zone_spans(ax_c, zones, track.length, kinds=("braking",), alpha=0.10, label=False)
    ax_c.fill_between(d, 0.0, cum, color=KERS_COLOUR, alpha=0.35, linewidth=0)
    ax_c.plot(d, cum, color=KERS_COLOUR, linewidth=1.6)
    ax_c.annotate(f"{cum[-1]:.1f} g per lap", (d[-1], cum[-1]), xytext=(-6, -4),
                  textcoords="offset points", ha="right", va="top", fontsize=9)
    ax_c.set_ylim(min(0.0, float(cum.min())) * 1.1, max(float(cum.max()), 1e-3) * 1.25)
    ax_c.set_ylabel("Fuel saved\nsince the line [g]")
    sector_lines(ax_c, track, annotate=False)

    power = ch["kers_power"].to_numpy() / 1e3
    zone_spans(ax_p, zones, track.length, kinds=("braking",), alpha=0.12, label=False)
    ev = result.evaluation
    signed_fill(ax_p, d, power,
                f"KERS deploying ({ev['released'] / 1e3:.0f} kJ released "
                f"{energy_point(p.rule_set.release_point, False)})",
                f"KERS harvesting ({ev['recovered'] / 1e3:.0f} kJ recovered "
                f"{energy_point(p.rule_set.recovery_point, True)})")
    rule_power_lines(ax_p, p.rule_set, power)
    ax_p.set_ylabel("KERS power at the wheels [kW]")
    sector_lines(ax_p, track, annotate=False)
    ax_s = ax_p.twinx()
    soc = np.asarray(result.state_of_charge) * 100.0
    ax_s.plot(d, soc, color=SOC_COLOUR, linewidth=1.4, label="state of charge (right axis)")
    ax_s.set_ylim(-5.0, 140.0)
    ax_s.set_yticks(np.arange(0, 101, 25))
    ax_s.set_ylabel("State of charge [%]")
    handles, labels = [], []
    for a in (ax_p, ax_s):
        h, lab = a.get_legend_handles_labels()
        handles += h
        labels += lab
    ax_p.legend(handles, labels, loc="lower right", ncols=2, fontsize=8, framealpha=0.9)
    distance_axis(ax_p, track)
    return fig


def traction_zones_by_length(problem) -> list[tuple[np.ndarray, float, float]]:
    """The traction zones of an optimiser problem's lap without KERS, longest first, merged
    over the line (a straight cut by the line is one zone): ``(segment indices, start
    distance [m], length [m])`` each."""
    track = problem.track
    n = track.n_segments
    zones = zones_of(problem.base, track)
    out = []
    for z in zones[zones["kind"] == "traction"].itertuples(index=False):
        idx = zone_segments(int(z.start_index), int(z.end_index), n)
        out.append((idx, float(z.start_distance), float(z.length)))
    out.sort(key=lambda item: -item[2])
    return out


def longest_traction_zone(problem) -> tuple[np.ndarray, float, float]:
    """``(segment indices, start distance [m], length [m])`` of the longest traction zone
    of an optimiser problem's lap without KERS (see :func:`traction_zones_by_length`)."""
    zones = traction_zones_by_length(problem)
    if not zones:
        raise ValueError("the lap has no traction zone")
    return zones[0]


def plot_fco_operating_points(result) -> Figure:
    """Engine operating points in the longest traction zone, without KERS and with the
    least-fuel KERS use, on the BSFC map (after Fig. 11 of SAE 2008-01-2964).

    The speed profile is the same, so each segment keeps its engine speed;
    with KERS the engine gives less torque. Each pair of points is joined by
    a thin line. When the optimum gives the longest zone no KERS at all, the
    longest zone where it does is shown instead (the title says so).

    Parameters
    ----------
    result : hybridlap.optimisers.fco.FCOResult

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = result.problem
    ch = result.channels
    t0_all = ch["engine_torque_no_kers"].to_numpy()
    t1_all = ch["engine_torque_fco"].to_numpy()
    zones = traction_zones_by_length(p)
    if not zones:
        raise ValueError("the lap has no traction zone")
    idx, start, length = zones[0]
    note = "longest traction zone"
    if not np.any(t1_all[idx] < t0_all[idx] - 1e-6):
        assisted = [z for z in zones if np.any(t1_all[z[0]] < t0_all[z[0]] - 1e-6)]
        if assisted:
            note = (f"longest traction zone with KERS (the longest, {zones[0][2]:,.0f} m from "
                    f"{zones[0][1]:,.0f} m, gets none)")
            idx, start, length = assisted[0]
    w = ch["engine_speed"].to_numpy()[idx] / RPM
    t0, t1 = t0_all[idx], t1_all[idx]
    dt = np.asarray(p.base.dt)[idx]
    fuel0 = float((ch["fuel_mass_flow_no_kers"].to_numpy()[idx] * dt).sum())
    fuel1 = float((ch["fuel_mass_flow_fco"].to_numpy()[idx] * dt).sum())
    energy = float((ch["kers_power"].to_numpy()[idx].clip(min=0.0) * dt).sum())
    helped = t1 < t0 - 1e-6

    fig, (ax,) = new_figure(9.5, 6.5)
    rpm_lo, rev, t_max = bsfc_background(fig, ax, p.car_k)
    if helped.any():
        segs = np.stack((np.column_stack((w[helped], t0[helped])),
                         np.column_stack((w[helped], t1[helped]))), axis=1)
        ax.add_collection(LineCollection(segs, colors="0.15", linewidths=0.5, alpha=0.5,
                                         zorder=3))
    on0 = t0 > 0.0
    ax.scatter(w[on0], t0[on0], s=14, color=BRAKING_COLOUR, alpha=0.8, linewidths=0,
               label=f"KERS off ({fuel0 * 1e3:.1f} g in the zone)", zorder=4)
    ax.scatter(w[helped], t1[helped], s=22, color=FCO_COLOUR, alpha=0.9, edgecolors="black",
               linewidths=0.4, marker="s", label=f"KERS on, least fuel ({fuel1 * 1e3:.1f} g; "
               f"{int(helped.sum())} of {idx.size} segments assisted, {energy / 1e3:.0f} kJ)",
               zorder=5)
    if helped.any():
        drop = float(np.mean(t0[helped] - t1[helped]))
        ax.text(0.05, 0.5, f"{int(helped.sum())} segments with KERS (green):\nengine torque "
                f"\u2212{drop:.0f} N\u00b7m on average\nat the same engine speed",
                transform=ax.transAxes, fontsize=8, va="center",
                bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9,
                      "edgecolor": "0.6"})
    ax.set_xlim(rpm_lo, rev + 500.0)
    ax.set_ylim(0.0, t_max * 1.12)
    ax.set_xlabel("Engine speed [rpm]")
    ax.set_ylabel("Engine torque [N\u00b7m]")
    end = (start + length) % p.track.length if start + length > p.track.length else start + length
    ax.set_title(optimiser_title(p, "Engine operating points (after Fig. 11)")
                 + f"\n{note}: {start:,.0f}\u2013{end:,.0f} m ({length:,.0f} m); same "
                 "engine speed, lower torque with KERS", fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.9)
    return fig


def plot_lto(result, comparison=None) -> Figure:
    """The fastest-lap KERS deployment: speed with and without KERS and the KERS power
    along the lap, and the energy per zone (the paper's Chart 1).

    Parameters
    ----------
    result : hybridlap.optimisers.lto.LTOResult
    comparison : DataFrame, optional
        Strategies to list under the zone chart: ``strategy``, ``lap_time_s``
        and ``vs_exact_s`` columns.

    Returns
    -------
    matplotlib.figure.Figure
    """
    p = result.problem
    track = p.track
    n = track.n_segments
    d = np.asarray(track.distance)
    zones = zones_of(p.base, track)
    fig = Figure(figsize=(14.5, 7.8), dpi=DPI, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=[2.5, 1.0], height_ratios=[1.3, 1.0])
    ax_v = fig.add_subplot(grid[0, 0])
    ax_p = fig.add_subplot(grid[1, 0], sharex=ax_v)
    compare = comparison is not None and len(comparison) > 0
    ax_z = fig.add_subplot(grid[0, 1] if compare else grid[:, 1])
    ax_h = fig.add_subplot(grid[1, 1]) if compare else None
    for ax in (ax_v, ax_p, ax_z) + ((ax_h,) if compare else ()):
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.set_axisbelow(True)

    v = np.asarray(result.lap.speed) * MS_TO_KMH
    base = np.asarray(p.base.speed) * MS_TO_KMH
    zone_spans(ax_v, zones, track.length, kinds=("braking",), alpha=0.12)
    ax_v.plot(d, base, color=NO_KERS_COLOUR, linestyle="--", linewidth=1.0,
              label=f"KERS off ({format_lap_time(result.lap_time_no_kers)})")
    ax_v.plot(d, v, color=SPEED_COLOUR, linewidth=1.3,
              label=f"KERS {p.layout.name}, {result.method} optimum "
              f"({format_lap_time(result.lap_time)})")
    deploy = np.asarray(result.kers.kers_force) > 0.0
    on_node = np.concatenate((deploy, [False])) | np.concatenate(([False], deploy))
    ax_v.plot(d, np.where(on_node, v, np.nan), color=KERS_COLOUR, linewidth=3.0, alpha=0.85,
              solid_capstyle="butt", label="KERS deploying")
    table = result.zone_table
    for row in table.itertuples(index=False):
        x = float(row.start_distance_m)
        ax_v.annotate(f"Z{int(row.zone)}", (x, float(np.interp(x, d, v))), xytext=(0, 8),
                      textcoords="offset points", fontsize=8, ha="left", color=KERS_COLOUR,
                      fontweight="bold")
    sector_lines(ax_v, track)
    ax_v.set_ylim(0.0, 1.12 * max(float(v.max()), float(base.max())))
    ax_v.set_ylabel("Speed [km/h]")
    ax_v.set_title(optimiser_title(p, "Lap time optimisation")
                   + f"\n{result.gain:+.3f} s vs KERS off, {result.kers.released / 1e3:.0f} kJ "
                   f"released; {result.method}: {result.laps_simulated:,} "
                   f"lap{'s' if result.laps_simulated != 1 else ''} simulated"
                   + (f" + {result.zone_runs:,} zone runs" if result.zone_runs else "")
                   + f" in {result.runtime:.2f} s", fontsize=10)
    ax_v.legend(loc="lower right", ncols=3, fontsize=8, framealpha=0.9)
    ax_v.tick_params(labelbottom=False)

    seg_v = track.step / np.asarray(result.lap.dt, dtype=float)
    power = np.asarray(result.kers.kers_force) * seg_v / 1e3
    zone_spans(ax_p, zones, track.length, kinds=("braking",), alpha=0.12, label=False)
    signed_fill(ax_p, d, power, "deploying", "harvesting")
    rule_power_lines(ax_p, p.rule_set, power)
    ax_p.set_ylabel("KERS power at the wheels [kW]")
    ax_s = ax_p.twinx()
    soc = np.asarray(p.kers_arrays.soc(result.kers.store_energy)) * 100.0
    ax_s.plot(d, soc[:n + 1], color=SOC_COLOUR, linewidth=1.3, label="state of charge (right)")
    ax_s.set_ylim(-5.0, 140.0)
    ax_s.set_yticks(np.arange(0, 101, 25))
    ax_s.set_ylabel("State of charge [%]")
    h1, l1 = ax_p.get_legend_handles_labels()
    h2, l2 = ax_s.get_legend_handles_labels()
    ax_p.legend(h1 + h2, l1 + l2, loc="lower right", ncols=4, fontsize=8, framealpha=0.9)
    sector_lines(ax_p, track, annotate=False)
    distance_axis(ax_p, track)

    if table.empty:
        ax_z.text(0.5, 0.5, "no KERS energy deployed", ha="center", va="center",
                  transform=ax_z.transAxes)
    else:
        y = np.arange(len(table))[::-1]
        kj = table["kers_energy_j"].to_numpy() / 1e3
        ax_z.barh(y, kj, color=KERS_COLOUR, height=0.65)
        for yi, row, e in zip(y, table.itertuples(index=False), kj):
            ax_z.text(e + 0.01 * kj.max(), yi,
                      f"{row.kers_energy_pct:.1f} %  "
                      f"({row.start_speed_mps * MS_TO_KMH:.0f} km/h, {row.length_m:.0f} m)",
                      va="center", fontsize=7.5, color="0.15")
        ax_z.set_yticks(y, [f"zone {int(z)}" for z in table["zone"]])
        ax_z.set_ylim(-0.6, max(len(table), 5) - 0.4)
        ax_z.set_xlim(0.0, 2.3 * float(kj.max()))
    ax_z.set_xlabel("KERS energy [kJ]")
    ax_z.set_title("Energy per traction zone (Chart 1)\nshare, start speed, zone length",
                   fontsize=10)
    if compare:
        c = comparison.reset_index(drop=True)
        y = np.arange(len(c))[::-1]
        delta = c["vs_exact_s"].to_numpy()
        colours = [FCO_COLOUR if name == "exact" else SPEED_COLOUR if name == result.method
                   else "0.55" for name in c["strategy"]]
        ax_h.barh(y, delta, color=colours, height=0.6)
        for yi, r, dv in zip(y, c.itertuples(index=False), delta):
            ax_h.text(dv + 0.01 * max(float(delta.max()), 1e-3), yi,
                      f"{format_lap_time(r.lap_time_s)} ({dv:+.3f} s)", va="center",
                      fontsize=7.5, color="0.15")
        ax_h.set_yticks(y, c["strategy"].tolist())
        ax_h.set_xlim(0.0, 1.9 * max(float(delta.max()), 1e-3))
        ax_h.set_xlabel("Lap time above the exact optimum [s]")
        ax_h.set_title("Rules of thumb against the optimum", fontsize=10)
    return fig


def _study_figure(width: float = 9.0, height: float = 5.5):
    fig, (ax,) = new_figure(width, height)
    return fig, ax


def plot_activation_study(table, title: str = "") -> Figure:
    """Lap time against the activation offset from the straights' start (after Fig. 13).

    Parameters
    ----------
    table : DataFrame
        From :func:`hybridlap.optimisers.studies.activation_point`.
    title : str
        Car, track, KERS and rules.
    """
    fig, ax = _study_figure()
    x = table["activation_offset_m"].to_numpy()
    no_kers = float((table["lap_time_s"] + table["gain_s"]).iloc[0])
    for col, colour, marker, label in (
            ("lap_time_s", SPEED_COLOUR, "o", "paper's deployment (max. power from the offset)"),
            ("lap_time_tyre_aware_s", TYRE_AWARE_COLOUR, "s",
             "tyre-aware (skips segments where the rear tyres are at their limit)")):
        y = table[col].to_numpy()
        ax.plot(x, y, color=colour, marker=marker, markersize=5, linewidth=1.5, label=label)
        i = int(np.argmin(y))
        ax.annotate(f"best {x[i]:.0f} m: {y[i]:.3f} s", (x[i], y[i]), xytext=(8, -16),
                    textcoords="offset points", fontsize=8, color=colour,
                    arrowprops={"arrowstyle": "-", "color": colour, "linewidth": 0.8})
    ax.axhline(no_kers, color=NO_KERS_COLOUR, linestyle="--", linewidth=1.0,
               label=f"KERS off ({no_kers:.3f} s)")
    lo = float(min(table["lap_time_s"].min(), table["lap_time_tyre_aware_s"].min()))
    ax.set_ylim(lo - 0.12 * (no_kers - lo), no_kers + 0.12 * (no_kers - lo))
    ax.set_xlabel("Activation point: distance from the start of each straight [m]")
    ax.set_ylabel("Lap time [s]")
    ax.set_title("Lap time against the KERS activation point, 50 % of the energy per "
                 "straight (after Fig. 13)" + (f"\n{title}" if title else ""), fontsize=10)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return fig


def plot_power_rate_study(table, title: str = "") -> Figure:
    """Lap time against the deployment power at equal energy.

    Parameters
    ----------
    table : DataFrame
        From :func:`hybridlap.optimisers.studies.power_rate`.
    title : str
        Car, track, KERS and rules.
    """
    fig, ax = _study_figure()
    x = table["power_kw"].to_numpy()
    no_kers = float((table["lap_time_s"] + table["gain_s"]).iloc[0])
    for col, colour, marker, label in (
            ("lap_time_s", SPEED_COLOUR, "o", "paper's deployment (from the straights' start)"),
            ("lap_time_tyre_aware_s", TYRE_AWARE_COLOUR, "s", "tyre-aware")):
        ax.plot(x, table[col].to_numpy(), color=colour, marker=marker, markersize=5,
                linewidth=1.5, label=label)
    for xi, yi, e in zip(x, table["lap_time_s"], table["released_kj"]):
        ax.annotate(f"{e:.0f} kJ", (xi, yi), xytext=(0, 7), textcoords="offset points",
                    fontsize=7, ha="center", color="0.3")
    ax.axhline(no_kers, color=NO_KERS_COLOUR, linestyle="--", linewidth=1.0,
               label=f"KERS off ({no_kers:.3f} s)")
    ax.set_xlabel("KERS power limit [kW]")
    ax.set_ylabel("Lap time [s]")
    ax.set_title("Lap time against the KERS power at equal energy (labels: energy released)"
                 + (f"\n{title}" if title else ""), fontsize=10)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    return fig


def plot_initial_speed_study(summary, profiles, title: str = "") -> Figure:
    """Speed profiles with all the energy on one of two equal straights (after Fig. 14).

    Top: speed with no KERS and with each choice; bottom: the speed gained
    over the lap without KERS, with the gain that Eq. (8) predicts for the
    released energy at the straight's entry speed.

    Parameters
    ----------
    summary, profiles : DataFrame
        From :func:`hybridlap.optimisers.studies.initial_speed`.
    title : str
        Car, track, KERS and rules.
    """
    d = profiles["distance_m"].to_numpy()
    base = profiles["speed_no_kers_mps"].to_numpy() * MS_TO_KMH
    fig, (ax_v, ax_d) = new_figure(11.0, 7.0, nrows=2, height_ratios=[1.3, 1.0])
    ax_v.plot(d, base, color="black", linestyle="--", linewidth=0.9, label="KERS off",
              zorder=5)
    colours = [SPEED_COLOUR, TYRE_AWARE_COLOUR, FCO_COLOUR, "#7570b3"]
    best = summary.loc[summary["lap_time_s"].idxmin()]
    for k, row in enumerate(summary.itertuples(index=False)):
        c = colours[k % len(colours)]
        v = profiles[f"speed_zone{int(row.zone)}_mps"].to_numpy() * MS_TO_KMH
        label = (f"all energy on zone {int(row.zone)} (entry {row.entry_speed_kmh:.0f} km/h): "
                 f"{row.lap_time_s:.3f} s, gain {row.gain_s:.3f} s")
        ax_v.plot(d, v, color=c, linewidth=1.4, label=label)
        dv = v - base
        ax_d.plot(d, dv, color=c, linewidth=1.4, label=f"zone {int(row.zone)}")
        i = int(np.argmax(dv))
        ax_d.annotate(f"simulated max {dv[i]:.1f} km/h\nEq. (8): {row.eq8_speed_gain_kmh:.1f} "
                      f"km/h at {row.entry_speed_kmh:.0f} km/h", (d[i], dv[i]), xytext=(8, 4),
                      textcoords="offset points", fontsize=8, color=c, va="bottom")
        ax_d.axhline(row.eq8_speed_gain_kmh, color=c, linestyle=":", linewidth=1.0)
    diff = float(summary["lap_time_s"].max() - summary["lap_time_s"].min())
    ax_v.set_ylim(0.0, 1.18 * float(np.nanmax(base)))
    ax_v.set_ylabel("Speed [km/h]")
    ax_v.set_title(f"Same energy on two equal straights with different entry speeds (after "
                   f"Fig. 14): zone {int(best['zone'])} is {diff:.3f} s faster"
                   + (f"\n{title}" if title else ""), fontsize=10)
    ax_v.legend(loc="lower right", fontsize=8, framealpha=0.9)
    top = max(float(summary["eq8_speed_gain_kmh"].max()), 1.0)
    ax_d.set_ylim(min(-0.05 * top, float(ax_d.get_ylim()[0])), 1.45 * top)
    ax_d.set_ylabel("Speed gain over KERS off [km/h]")
    ax_d.legend(loc="upper left", fontsize=8, framealpha=0.9,
                title="dotted: Eq. (8) \u0394v = \u221a(v0\u00b2 + 2\u0394E/m_eq) \u2212 v0",
                title_fontsize=8)
    ax_d.set_xlabel("Distance [m]")
    ax_d.set_xlim(float(d[0]), float(d[-1]))
    return fig


def plot_gradient_study(table, title: str = "") -> Figure:
    """Lap time gained with all the energy uphill or downhill (after Fig. 15).

    Parameters
    ----------
    table : DataFrame
        From :func:`hybridlap.optimisers.studies.gradient`.
    title : str
        Car, track, KERS and rules.
    """
    fig, ax = _study_figure(8.0, 5.5)
    t = table.sort_values("mean_gradient_pct", ascending=False).reset_index(drop=True)
    names = [("uphill" if g > 0 else "downhill" if g < 0 else "flat")
             + f"\nzone {int(z)}, {g:+.1f} %" for z, g in zip(t["zone"], t["mean_gradient_pct"])]
    gains = t["gain_s"].to_numpy()
    colours = [BRAKING_COLOUR if g > 0 else SPEED_COLOUR for g in t["mean_gradient_pct"]]
    x = np.arange(len(t))
    ax.bar(x, gains, color=colours, width=0.55)
    for xi, g, lt, e in zip(x, gains, t["lap_time_s"], t["released_kj"]):
        ax.text(xi, g, f"{g:.3f} s\n(lap {lt:.3f} s, {e:.0f} kJ)", ha="center", va="bottom",
                fontsize=8)
    ax.set_xticks(x, names)
    ax.set_ylim(0.0, 1.25 * max(float(gains.max()), 1e-3))
    ax.set_ylabel("Lap time gain vs KERS off [s]")
    if len(t) >= 2:
        sub = f"; difference {abs(gains[0] - gains[-1]) * 1e3:.1f} ms"
    else:
        sub = ""
    ax.set_title("All the KERS energy on the uphill or the downhill straight (after Fig. 15)"
                 + sub + (f"\n{title}" if title else ""), fontsize=10)
    return fig


def plot_zone_study(table, title: str = "") -> Figure:
    """The exact optimum's energy share per traction zone against the zone's length
    and entry speed (after Fig. 16).

    Parameters
    ----------
    table : DataFrame
        From :func:`hybridlap.optimisers.studies.zone_analysis`.
    title : str
        Car, track, KERS and rules.
    """
    fig = Figure(figsize=(12.0, 5.5), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    share = table["kers_energy_pct"].to_numpy()
    used = share > 0.0
    for ax, col, label in ((axes[0], "length_m", "Traction zone length [m]"),
                           (axes[1], "entry_speed_kmh", "Speed at the zone start [km/h]")):
        ax.grid(True, linewidth=0.5, alpha=0.5)
        ax.set_axisbelow(True)
        x = table[col].to_numpy()
        ax.scatter(x[~used], share[~used], s=28, color="0.6", label="no energy", zorder=3)
        ax.scatter(x[used], share[used], s=46, color=KERS_COLOUR, edgecolor="black",
                   linewidth=0.5, label="energy deployed", zorder=4)
        span = max(float(np.ptp(x)), 1e-9)
        placed: list[tuple[float, float]] = []
        for i in np.argsort(x[used], kind="stable"):
            xi, yi = float(x[used][i]), float(share[used][i])
            z = int(table["zone"].to_numpy()[used][i])
            # stack the labels of points that nearly coincide
            near = sum(1 for px, py in placed if abs(px - xi) < 0.04 * span and abs(py - yi) < 3.0)
            placed.append((xi, yi))
            ax.annotate(f"Z{z}", (xi, yi), xytext=(5, 4 + 10 * near), textcoords="offset points",
                        fontsize=8)
        ax.set_xlabel(label)
    axes[0].set_ylabel("Share of the lap's KERS energy [%]")
    axes[0].set_ylim(-3.0, max(float(share.max()), 10.0) * 1.12)
    axes[0].legend(loc="upper left", fontsize=8, framealpha=0.9)
    gain = ""
    if "lap_time_s" in table.attrs and "lap_time_no_kers_s" in table.attrs:
        gain = (f": lap {format_lap_time(table.attrs['lap_time_s'])}, "
                f"{table.attrs['lap_time_no_kers_s'] - table.attrs['lap_time_s']:+.3f} s vs "
                "KERS off")
    fig.suptitle("Optimal KERS energy per traction zone against zone length and entry speed "
                 f"(after Fig. 16){gain}" + (f"\n{title}" if title else ""), fontsize=10)
    return fig


def plot_fco_grid(table, title: str = "") -> Figure:
    """FCO accuracy against runtime for several state-grid steps (after Fig. 8).

    Parameters
    ----------
    table : DataFrame
        One row per energy step: ``energy_step_kj``, ``runtime_s``,
        ``fuel_error_pct`` (against the finest step) and ``saving_pct``.
    title : str
        Car, track, KERS and rules.
    """
    fig = Figure(figsize=(12.0, 5.2), dpi=DPI, layout="constrained")
    axes = fig.subplots(1, 2)
    ax, ax_s = axes
    for a in axes:
        a.grid(True, which="both", linewidth=0.5, alpha=0.4)
        a.set_axisbelow(True)
    t = table.sort_values("energy_step_kj", ascending=False)
    err = np.abs(t["fuel_error_pct"].to_numpy())
    rt = t["runtime_s"].to_numpy()
    steps = t["energy_step_kj"].to_numpy()
    ref = float(steps.min())
    pos = (err > 0.0) & (steps > ref)
    ax.plot(rt[pos], err[pos], color=SPEED_COLOUR, marker="o", linewidth=1.4,
            label="error of the coarser grids")
    for x, y, s_kj in zip(rt[pos], err[pos], steps[pos]):
        ax.annotate(f"{s_kj:g} kJ", (x, y), xytext=(6, 4), textcoords="offset points",
                    fontsize=8)
    same = (err == 0.0) & (steps > ref)
    ref_rt = float(rt[steps == ref][0])
    ax.axvline(ref_rt, color="0.3", linestyle="--", linewidth=1.0,
               label=f"reference: the {ref:g} kJ grid ({ref_rt:.2f} s)"
               + (f"; {', '.join(f'{x:g}' for x in steps[same])} kJ equal to it"
                  if same.any() else ""))
    ax.set_xscale("log")
    if pos.any():
        ax.set_yscale("log")
    ax.set_xlabel("Runtime of the dynamic programme [s]")
    ax.set_ylabel(f"|fuel error| against the {ref:g} kJ grid [% of the lap's fuel]")
    ax.set_title("Accuracy against runtime", fontsize=10)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax_s.plot(steps, t["saving_pct"].to_numpy(), color=FCO_COLOUR, marker="s", linewidth=1.4)
    for x, y, n_levels in zip(steps, t["saving_pct"], t["state_levels"]):
        ax_s.annotate(f"{int(n_levels)} levels", (x, y), xytext=(0, -14),
                      textcoords="offset points", fontsize=7, ha="center", color="0.3")
    ax_s.set_xscale("log")
    ax_s.set_xticks(steps, [f"{x:g}" for x in steps])
    ax_s.minorticks_off()
    ax_s.invert_xaxis()
    ax_s.margins(y=0.15)
    ax_s.set_xlabel("State grid step \u0394E [kJ]")
    ax_s.set_ylabel("Fuel saving against the lap without KERS [%]")
    ax_s.set_title("Fuel saving against the grid step", fontsize=10)
    fig.suptitle("FCO state-grid study (after Fig. 8 of SAE 2008-01-2964)"
                 + (f"\n{title}" if title else ""), fontsize=11)
    return fig
