"""The environments' ``rgb_array`` frames: a map (or the course) in ENU metres with the track.

matplotlib's object API (``Figure`` + Agg canvas, no pyplot state), imported when a frame is drawn.
"""

from __future__ import annotations

import numpy as np

#: Frame size [inches] at FRAME_DPI: 480 x 400 pixels.
FRAME_SIZE_IN = (4.8, 4.0)
FRAME_DPI = 100


def map_frame(xs, ys, values, track, boat, target, title: str, course=None) -> np.ndarray:
    """(h, w, 3) uint8: ``values`` (ny, nx) at cell centres ``xs``, ``ys`` [m] (NaN: not drawn; None:
    no map), ``track`` (k, 2) [m], the ``boat`` (2,) and ``target`` (2,) or None, ``course`` (n, 2) or None."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=FRAME_SIZE_IN, dpi=FRAME_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    if values is not None:
        mesh = ax.pcolormesh(xs, ys, values, shading="nearest", cmap="viridis_r")
        fig.colorbar(mesh, ax=ax, label="mean depth [m]")
    if course is not None:
        ax.plot(course[:, 0], course[:, 1], "k--", lw=0.8, marker="o", ms=3)
    track = np.asarray(track, dtype=float).reshape(-1, 2)
    ax.plot(track[:, 0], track[:, 1], "-", color="tab:red", lw=1.0)
    ax.plot(*np.asarray(boat, dtype=float), "o", color="tab:red", ms=5)
    if target is not None:
        ax.plot(*np.asarray(target, dtype=float), "x", color="k", ms=7)
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
