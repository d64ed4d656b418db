"""The trial figures and the one map style that trial, sweep and replay figures share.

Drawn with matplotlib's object API (``Figure`` + Agg canvas, no pyplot state),
so figures can be made from worker processes, and written atomically. Maps are
in ENU metres (x east, y north) with depth in metres, positive down (deeper is
darker, as on a chart); land is tan. Uncertainty is drawn as the predictive
standard deviation [m] (the units of depth) everywhere.

The builders (``*_figure``) return a Figure, so tests read their content (axes, scales,
markers); :func:`draw_trial_figures` writes them as PNG files.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from asvsim.core.io import atomic_write_png

DPI = 110
#: Land (NaN) is drawn in this colour, so it never reads as shallow water.
LAND_COLOUR = "#d8c9a3"
DEPTH_CMAP = "viridis_r"
SD_CMAP = "magma"
DEPTH_LABEL = "depth [m]"
SD_LABEL = "predictive s.d. of depth [m]"
#: Markers shared by every map figure (trial, sweep, replay).
TRACK_STYLE = {"color": "tab:blue", "lw": 0.8}
START_STYLE = {"marker": "o", "color": "red", "ms": 6, "ls": "none"}
BV_STYLE = {"marker": "o", "color": "yellow", "mec": "black", "mew": 0.5, "ms": 4, "ls": "none"}
WAYPOINT_STYLE = {"marker": "X", "color": "white", "mec": "black", "mew": 0.6, "ms": 7, "ls": "none"}
#: Vertical markers on the curves: accepted re-estimations and a dynamic world's frame changes.
REESTIMATION_STYLE = {"color": "tab:gray", "lw": 0.6, "alpha": 0.6}
FRAME_STYLE = {"color": "tab:purple", "lw": 1.0, "ls": "--", "alpha": 0.8}


@dataclass(frozen=True)
class Curves:
    """What the curve figure plots: per-sample metrics and the events along them.

    metrics: rows of asvsim.mission.trial.METRICS_COLUMNS; flat_prior_nmse: NMSE of the flat
    map at the prior mean; truth_var [m^2]: variance of the truth (flat MSE = NMSE x it);
    frame_changes: samples after which a dynamic world's new frame began.
    """

    metrics: np.ndarray
    flat_prior_nmse: float
    truth_var: float
    frame_changes: tuple[int, ...] = ()


def save(fig: Figure, path: Path) -> Path:
    """Write ``fig`` as a PNG atomically."""
    return atomic_write_png(path, fig, DPI)


def draw_map(fig: Figure, ax, x, y, values, label: str, cmap: str, vmin=None, vmax=None):
    """``values`` (ny, nx) on axes ``x``, ``y`` [m] with a colour bar labelled ``label``; returns the mesh."""
    ax.set_facecolor(LAND_COLOUR)
    mesh = ax.pcolormesh(x, y, values, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label=label)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal")
    return mesh


def draw_overlay(ax, path_xy=None, bv_inputs=None, waypoints=None) -> None:
    """The track (k, 2), its start, the BV points (m, 2) and the plan's waypoints (w, 2) [m], with a
    legend outside the axes (right), so it never covers the track."""
    if path_xy is not None and len(path_xy):
        ax.plot(path_xy[:, 0], path_xy[:, 1], label="path (true)", **TRACK_STYLE)
        ax.plot(path_xy[:1, 0], path_xy[:1, 1], label="start", **START_STYLE)
    if bv_inputs is not None and len(bv_inputs):
        ax.plot(bv_inputs[:, 0], bv_inputs[:, 1], label=f"BV points ({len(bv_inputs)})", **BV_STYLE)
    if waypoints is not None and len(waypoints):
        ax.plot(waypoints[:, 0], waypoints[:, 1], label=f"waypoints ({len(waypoints)})", **WAYPOINT_STYLE)
    if ax.get_lines():
        ax.legend(loc="upper left", bbox_to_anchor=(1.25, 1.0), fontsize=7, framealpha=0.8)


def sd_map(var: np.ndarray) -> np.ndarray:
    """The standard deviation [m] of a variance map [m^2] (negative round-off clamped to 0)."""
    return np.sqrt(np.maximum(var, 0.0))


def map_figure(x, y, values, title: str, label: str, cmap: str, vmin=None, vmax=None, **overlay) -> Figure:
    """One map (see draw_map) with the optional ``overlay`` of draw_overlay."""
    fig = Figure(figsize=(7.5, 5.0))
    ax = fig.add_subplot()
    draw_map(fig, ax, x, y, values, label, cmap, vmin, vmax)
    if overlay:
        draw_overlay(ax, **overlay)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def mark_events(ax, metrics: np.ndarray, frame_changes=()) -> None:
    """Grey lines at the accepted re-estimations, purple dashes at a dynamic world's frame changes."""
    for s in metrics[metrics[:, 7] > 0, 0]:
        ax.axvline(s, **REESTIMATION_STYLE)
    for s in frame_changes:
        ax.axvline(s, **FRAME_STYLE)


def curves_figure(curves: Curves, title: str) -> Figure:
    """MSE and NMSE (log axes) with the flat-prior level, and the calibration (coverage95) panel."""
    m = curves.metrics
    fig = Figure(figsize=(7.0, 8.0))
    ax_mse, ax_nmse, ax_cov = fig.subplots(3, 1, sharex=True)
    flat = (curves.flat_prior_nmse * curves.truth_var, curves.flat_prior_nmse)
    for ax, col, name, unit, level in ((ax_mse, 3, "MSE", " [m$^2$]", flat[0]),
                                       (ax_nmse, 4, "NMSE", "", flat[1])):
        values = m[:, col] if len(m) else np.empty(0)
        ax.plot(m[:, 0] if len(m) else [], values, color="tab:blue", lw=1.2, label=name)
        if np.isfinite(level) and level > 0:
            ax.axhline(level, color="black", ls=":", lw=1.0, label=f"flat map at the prior mean ({level:.3g})")
        ax.set_yscale("log")
        ax.set_ylabel(f"{name}{unit}")
        mark_events(ax, m, curves.frame_changes)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    scored = m[np.isfinite(m[:, 12])] if len(m) else np.empty((0, 13))
    ax_cov.plot(scored[:, 0], scored[:, 12], "o-", color="tab:green", ms=3, lw=1.0, label="coverage95")
    ax_cov.axhline(0.95, color="black", ls=":", lw=1.0, label="nominal 0.95")
    ax_cov.set_ylim(0.0, 1.02)
    ax_cov.set_ylabel("95 % interval coverage")
    mark_events(ax_cov, m, curves.frame_changes)
    ax_cov.grid(True, alpha=0.3)
    ax_cov.legend(fontsize=7, loc="lower right")
    events = "grey: re-estimations" + ("; purple dashes: new frames of the world" if curves.frame_changes else "")
    ax_cov.set_xlabel(f"samples ({events})")
    ax_mse.set_title(f"error and calibration vs samples\n{title}", fontsize=9)
    fig.tight_layout()
    return fig


def draw_trial_figures(folder: Path, x: np.ndarray, y: np.ndarray, maps: dict, bv_inputs: np.ndarray,
                       path_xy: np.ndarray, curves: Curves, title: str, truth_grid: tuple,
                       waypoints: np.ndarray | None = None) -> list[Path]:
    """Write truth.png, prediction.png, variance.png, path.png and mse.png into ``folder``.

    maps: "mean", "var" (ny, nx) on the evaluation axes ``x``, ``y`` [m]; truth_grid: (x, y,
    depth) of the truth at its own resolution [m]; bv_inputs (m, 2), path_xy (k, 2) true ping
    positions and waypoints (w, 2) the plans' waypoints [m].
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tx, ty, tdepth = truth_grid
    finite = tdepth[np.isfinite(tdepth)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (None, None)
    grid = f"evaluation grid {len(x)} x {len(y)} nodes"
    figures = {
        "truth.png": map_figure(tx, ty, tdepth, f"truth ({len(tx)} x {len(ty)} grid, as loaded)\n{title}",
                                f"true {DEPTH_LABEL}", DEPTH_CMAP, lo, hi),
        "prediction.png": map_figure(x, y, maps["mean"], f"predicted mean on the {grid}\n{title}",
                                     f"predicted {DEPTH_LABEL}", DEPTH_CMAP, lo, hi),
        "variance.png": map_figure(x, y, sd_map(maps["var"]), f"predictive standard deviation on the {grid}\n"
                                   f"{title}", SD_LABEL, SD_CMAP),
        "path.png": map_figure(tx, ty, tdepth, f"path, BV set and waypoints over the truth\n{title}",
                               f"true {DEPTH_LABEL} (background)", "Greys", lo, hi, path_xy=path_xy,
                               bv_inputs=bv_inputs, waypoints=waypoints),
        "mse.png": curves_figure(curves, title),
    }
    return [save(fig, folder / name) for name, fig in figures.items()]
