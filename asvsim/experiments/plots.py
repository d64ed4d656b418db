"""``asvsim plot SWEEPDIR``: PNG figures of a sweep that read without the code.

- ``curves_<world>_<platform>_rho<r>.png``: mean (line) and spread (band: +/- one standard
  deviation over seeds; dotted: min and max) of MSE [m^2] and NMSE against samples, one colour
  per planner: the paper's comparison figure. A cross marks where a planner's trials end.
- ``rho0_<world>_<platform>.png`` (when the sweep has several rho0): final NMSE and the number
  of hyperparameter re-estimations against rho0, per planner.
- ``map_<trial_id>.png`` for each trial named with ``--maps``: truth, predicted depth, predictive
  standard deviation and the true path with the basis vectors (from the trial's model.npz).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: figures go to files only
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from asvsim.core.io import atomic_write_png  # noqa: E402
from asvsim.errors import SweepError  # noqa: E402
from asvsim.experiments.analysis import (curve_stats, group_rows, load_curve, load_results,  # noqa: E402
                                   mean_sd)
from asvsim.experiments.config import slug  # noqa: E402
from asvsim.mission.figures import (DEPTH_CMAP, DEPTH_LABEL, SD_CMAP, SD_LABEL, draw_map,  # noqa: E402
                                    draw_overlay, sd_map)
from asvsim.mission.figures import save as save_figure  # noqa: E402
from asvsim.mission.trial import RunFolder  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: Fixed colours so a planner looks the same in every figure.
PLANNER_COLOURS = {"informative": "tab:blue", "informative-path": "tab:purple", "lawnmower-high": "tab:green",
                   "lawnmower-low": "tab:olive", "random": "tab:red"}
METRIC_LABELS = {"mse": "MSE of the depth map [m$^2$]",
                 "nmse": "NMSE (MSE / variance of the true depth)"}


def _colour(planner: str, i: int) -> str:
    return PLANNER_COLOURS.get(planner, f"C{i % 10}")


def _save(fig, path: Path) -> Path:
    """Write the PNG atomically (a killed plot leaves no half image) and free the figure."""
    out = atomic_write_png(path, fig, 120, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_curves(sweepdir: Path, rows: list[dict], out: Path) -> list[Path]:
    """One error-curve figure per (world, platform, rho0)."""
    paths = []
    for (world, platform, rho0), group in group_rows(rows, ("world", "platform", "rho0")).items():
        pooled = len({r["trial_id"].split("__")[0] for r in group}) > 1
        fig, axes = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
        by_planner = group_rows(group, ("planner",))
        for i, ((planner,), trials) in enumerate(by_planner.items()):
            curves = [load_curve(sweepdir / r["trial_id"]) for r in trials]
            colour = _colour(planner, i)
            for ax, metric in zip(axes, ("mse", "nmse")):
                try:
                    st = curve_stats(curves, metric)
                except ValueError:  # every value diverged: say so instead of drawing nothing
                    ax.plot([], [], color=colour, label=f"{planner}: no finite {metric} values")
                    continue
                ax.plot(st.samples, st.mean, color=colour,
                        label=f"{planner} (mean of {len(curves)} trial{'s' * (len(curves) > 1)})")
                # Clipped to the min-max range: a log axis cannot show mean - sd < 0.
                ax.fill_between(st.samples, np.maximum(st.mean - st.std, st.lo),
                                np.minimum(st.mean + st.std, st.hi), color=colour, alpha=0.2,
                                linewidth=0)
                ax.plot(st.samples, st.lo, color=colour, linestyle=":", linewidth=0.7)
                ax.plot(st.samples, st.hi, color=colour, linestyle=":", linewidth=0.7)
                end = st.samples[-1]
                ax.plot([end], [st.mean[-1]], marker="x", color=colour, markersize=8)
        for ax, metric in zip(axes, ("mse", "nmse")):
            ys = np.concatenate([np.asarray(line.get_ydata(), float) for line in ax.get_lines()]
                                + [np.empty(0)])
            if ys.size and np.all(ys > 0):
                ax.set_yscale("log")
                # Explicit decades: autoscaling a diverged run's ~1e308 overflows the ticker.
                ax.set_ylim(10.0 ** np.floor(np.log10(ys.min())),
                            10.0 ** min(300.0, np.ceil(np.log10(ys.max()))))
            ax.set_xlabel("samples (depth soundings taken)")
            ax.set_ylabel(METRIC_LABELS[metric])
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
        over = "seeds and worlds" if pooled else "seeds"
        fig.suptitle(f"Mapping error vs samples: world {world}, {platform} platform, "
                     f"rho0 = {rho0:g}\nline: mean over trials ({over}); band: +/- 1 s.d.; "
                     "dotted: min/max; x: where the trials end")
        paths.append(_save(fig, out / f"curves_{slug(world)}_{platform}_rho{rho0:g}.png"))
    return paths


def plot_rho0(rows: list[dict], out: Path) -> list[Path]:
    """Final NMSE and re-estimation count against rho0, one figure per (world, platform)."""
    paths = []
    for (world, platform), group in group_rows(rows, ("world", "platform")).items():
        if len({r["rho0"] for r in group}) < 2:
            continue
        fig, (ax_err, ax_re) = plt.subplots(1, 2, figsize=(12, 5), layout="constrained")
        for i, ((planner,), trials) in enumerate(group_rows(group, ("planner",)).items()):
            colour = _colour(planner, i)
            per_rho = sorted(group_rows(trials, ("rho0",)).items())
            rho = [k[0] for k, _ in per_rho]
            for ax, key in ((ax_err, "final_nmse"), (ax_re, "reestimations")):
                stats = [mean_sd(r[key] for r in v) for _, v in per_rho]
                ax.errorbar(rho, [s[0] for s in stats],
                            yerr=[0 if np.isnan(s[1]) else s[1] for s in stats],
                            color=colour, marker="o", capsize=3,
                            label=f"{planner} (mean +/- 1 s.d. over trials)")
        ax_err.set_ylabel("final NMSE (MSE / variance of the true depth)")
        ax_re.set_ylabel("hyperparameter re-estimations per trial")
        for ax in (ax_err, ax_re):
            ax.set_xlabel("rho0: fraction of basis vectors replaced that triggers re-estimation")
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.suptitle(f"Re-estimation threshold sweep: world {world}, {platform} platform")
        paths.append(_save(fig, out / f"rho0_{slug(world)}_{platform}.png"))
    return paths


def plot_map(folder: Path, out: Path) -> Path:
    """Truth, predicted depth, predictive s.d. and the path with the basis vectors of one trial
    (from its model.npz: maps on the evaluation grid, ``bv_inputs``, ``path_true``), in the
    trial figures' style (asvsim.mission.figures)."""
    model_path = folder / "model.npz"
    if not model_path.is_file():
        raise SweepError(f"{folder}: no model.npz (not a finished trial folder)")
    with np.load(model_path) as model:
        m = {k: model[k] for k in model.files}
    x, y = m["x"], m["y"]
    depth_range = (np.nanmin(m["truth"]), np.nanmax(m["truth"]))
    fig = Figure(figsize=(24, 5), layout="constrained")
    axes = fig.subplots(1, 4)
    panels = ((m["truth"], "Truth", f"true {DEPTH_LABEL}", DEPTH_CMAP, depth_range),
              (m["mean"], "Predicted depth (SOGP mean)", f"predicted {DEPTH_LABEL}", DEPTH_CMAP, depth_range),
              (sd_map(m["var"]), "Uncertainty", SD_LABEL, SD_CMAP, (None, None)),
              (m["mean"], "Path and basis vectors", f"predicted {DEPTH_LABEL}", DEPTH_CMAP, depth_range))
    for ax, (field, title, label, cmap, (vmin, vmax)) in zip(axes, panels):
        draw_map(fig, ax, x, y, field, label, cmap, vmin, vmax)
        ax.set_title(title)
    draw_overlay(axes[3], path_xy=m["path_true"], bv_inputs=m["bv_inputs"])
    fig.suptitle(f"Trial {folder.name}")
    return save_figure(fig, out / f"map_{folder.name}.png")


def plot_sweep(sweepdir: str | Path, out: str | Path | None = None,
               maps: list[str] = (), pool_worlds: bool = False) -> list[Path]:
    """All figures of a sweep directory; returns the PNG paths written.

    ``out`` (default SWEEPDIR/figures) must be absent or an empty folder, as a trial's; it
    appears only once every figure is drawn.
    pool_worlds: treat the sweep's worlds (e.g. seeded lake variants) as one set of
    repetitions, so each figure shows the spread over worlds and seeds together.
    """
    sweepdir = Path(sweepdir)
    target = RunFolder(Path(out) if out is not None else sweepdir / "figures")  # checked before any work
    rows = load_results(sweepdir)
    if not rows:
        raise SweepError(f"{sweepdir}: no finished trials to plot")
    known = {r["trial_id"] for r in rows}
    unknown = [tid for tid in maps if tid not in known]
    if unknown:
        raise SweepError(f"--maps: {unknown[0]!r} is not a finished trial of {sweepdir}")
    if pool_worlds:
        label = f"{len({r['world'] for r in rows})} worlds pooled"
        rows = [dict(r, world=label) for r in rows]
    with target:
        paths = plot_curves(sweepdir, rows, target.path) + plot_rho0(rows, target.path)
        paths += [plot_map(sweepdir / tid, target.path) for tid in maps]
    return target.final_paths(paths)
