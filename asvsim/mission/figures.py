"""The paper's kinds of trial figure, as PNG files: truth, predicted map, variance map, path, MSE curve.

Drawn with matplotlib's object API (``Figure`` + Agg canvas, no pyplot state),
so figures can be made from worker processes, and written atomically. Maps are
in ENU metres (x east, y north) with depth in metres, positive down (deeper is
darker, as on a chart); land is tan.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from asvsim.core.io import atomic_write_png

DPI = 110
#: Land (NaN) is drawn in this colour, so it never reads as shallow water.
LAND_COLOUR = "#d8c9a3"


def _save(fig: Figure, path: Path) -> None:
    atomic_write_png(path, fig, DPI)


def _map(path: Path, x, y, values, title: str, label: str, cmap: str, vmin=None, vmax=None,
         overlay=None) -> None:
    fig = Figure(figsize=(6.0, 5.0))
    ax = fig.add_subplot()
    ax.set_facecolor(LAND_COLOUR)
    mesh = ax.pcolormesh(x, y, values, shading="nearest", cmap=cmap, vmin=vmin, vmax=vmax)
    fig.colorbar(mesh, ax=ax, label=label)
    if overlay is not None:
        overlay(ax)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def draw_trial_figures(folder: Path, x: np.ndarray, y: np.ndarray, maps: dict, bv_inputs: np.ndarray,
                       path_xy: np.ndarray, metrics: np.ndarray, title: str) -> None:
    """Write truth.png, prediction.png, variance.png, path.png and mse.png into ``folder``.

    maps: "truth", "mean", "var" (ny, nx) on the axes ``x``, ``y`` [m]; bv_inputs
    (m, 2) and path_xy (k, 2) true ping positions [m]; metrics: rows of
    asvsim.mission.trial.METRICS_COLUMNS.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    finite = maps["truth"][np.isfinite(maps["truth"])]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (None, None)
    _map(folder / "truth.png", x, y, maps["truth"], f"truth\n{title}", "depth [m]", "viridis_r", lo, hi)
    _map(folder / "prediction.png", x, y, maps["mean"], f"predicted mean\n{title}", "depth [m]",
         "viridis_r", lo, hi)
    _map(folder / "variance.png", x, y, maps["var"], f"predictive variance\n{title}", "variance [m$^2$]",
         "magma")

    def path_overlay(ax) -> None:
        if len(path_xy):
            ax.plot(path_xy[:, 0], path_xy[:, 1], color="tab:blue", lw=0.8, label="path")
            ax.plot(path_xy[0, 0], path_xy[0, 1], "o", color="red", ms=6, label="start")
        if len(bv_inputs):
            ax.plot(bv_inputs[:, 0], bv_inputs[:, 1], "o", color="yellow", mec="black", mew=0.5, ms=4,
                    label="BV points")
        ax.legend(loc="upper right", fontsize=7, framealpha=0.6)

    _map(folder / "path.png", x, y, maps["truth"], f"path and BV set\n{title}", "depth [m]", "Greys",
         lo, hi, overlay=path_overlay)

    fig = Figure(figsize=(6.5, 4.0))
    ax = fig.add_subplot()
    if len(metrics):
        ax.plot(metrics[:, 0], metrics[:, 3], color="tab:blue", lw=1.2, label="MSE")
        for s in metrics[metrics[:, 7] > 0, 0]:
            ax.axvline(s, color="tab:gray", lw=0.5, alpha=0.5)
        ax.set_ylim(bottom=0.0)
    ax.set_xlabel("samples (grey lines: hyperparameter re-estimations)")
    ax.set_ylabel("MSE [m$^2$]")
    ax.set_title(f"MSE vs samples\n{title}", fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    _save(fig, folder / "mse.png")
