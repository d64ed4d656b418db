"""The trial figures by their content (axes, scales, levels, markers), and report.html offline."""

import base64
import re

import numpy as np
import pytest
from matplotlib.collections import QuadMesh

from asvsim.mission.figures import (
    BV_STYLE,
    WAYPOINT_STYLE,
    Curves,
    curves_figure,
    map_figure,
)
from asvsim.mission.report import REPORT_FIGURES, report_html, write_report
from asvsim.mission.trial import FIGURE_FILES, METRICS_COLUMNS


def _metrics(n=60, every=20, reestimated=(25, 41)):
    m = np.full((n, len(METRICS_COLUMNS)), np.nan)
    m[:, 0] = np.arange(1, n + 1)
    m[:, 3] = 4.0 / np.sqrt(m[:, 0])                      # mse [m^2]
    m[:, 4] = m[:, 3] / 2.0                               # nmse (truth variance 2 m^2)
    m[:, 7] = 0
    m[np.isin(m[:, 0], reestimated), 7] = 1
    m[every - 1::every, 12] = np.linspace(0.7, 0.9, n // every)
    return m


def _vlines(ax):
    return sorted(line.get_xdata()[0] for line in ax.get_lines()
                  if len(line.get_xdata()) == 2 and line.get_xdata()[0] == line.get_xdata()[1])


def test_curves_are_on_log_axes_with_the_flat_prior_level():
    m = _metrics()
    fig = curves_figure(Curves(m, flat_prior_nmse=1.5, truth_var=2.0, frame_changes=(30,)), "t")
    ax_mse, ax_nmse, ax_cov = fig.axes
    assert ax_mse.get_yscale() == "log" and ax_nmse.get_yscale() == "log"
    assert "MSE" in ax_mse.get_ylabel() and ax_nmse.get_ylabel() == "NMSE"
    for ax, level, col in ((ax_mse, 3.0, 3), (ax_nmse, 1.5, 4)):       # flat MSE = NMSE x var(truth)
        flat = [ln for ln in ax.get_lines() if (ln.get_label() or "").startswith("flat map")]
        assert len(flat) == 1 and np.allclose(flat[0].get_ydata(), level)
        curve = next(ln for ln in ax.get_lines() if ln.get_label() in ("MSE", "NMSE"))
        np.testing.assert_array_equal(curve.get_ydata(), m[:, col])
        # re-estimations at 25 and 41 (and the frame change at 30) as vertical lines
        assert _vlines(ax) == [25, 30, 41]
    cov = next(ln for ln in ax_cov.get_lines() if ln.get_label() == "coverage95")
    np.testing.assert_array_equal(cov.get_xdata(), [20, 40, 60])        # only the scored rows
    assert any(np.allclose(ln.get_ydata(), 0.95) for ln in ax_cov.get_lines())
    assert "frames" in ax_cov.get_xlabel()


def test_path_map_shows_every_marker_with_the_legend_off_the_track():
    x, y = np.linspace(0, 50, 26), np.linspace(0, 40, 21)
    depth = np.add.outer(y, x) / 10
    path = np.column_stack([np.linspace(5, 45, 30), np.linspace(5, 35, 30)])
    bv, wp = path[::3], np.array([[10.0, 10.0], [40.0, 30.0], [20.0, 35.0]])
    fig = map_figure(x, y, depth, "path", "true depth [m]", "Greys", path_xy=path, bv_inputs=bv, waypoints=wp)
    ax = fig.axes[0]
    mesh = next(c for c in ax.collections if isinstance(c, QuadMesh))
    assert mesh.get_array().shape == depth.shape                 # drawn at the grid's own resolution
    by_marker = {ln.get_marker(): ln for ln in ax.get_lines()}
    assert len(by_marker[BV_STYLE["marker"]].get_xdata()) == len(bv)
    assert len(by_marker[WAYPOINT_STYLE["marker"]].get_xdata()) == 3
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("east [m]", "north [m]")
    fig.canvas.draw()
    legend, axes_box = ax.get_legend().get_window_extent(), ax.get_window_extent()
    assert legend.x0 > axes_box.x1                               # outside the map, right of it


def test_the_report_embeds_every_trial_figure_offline(tmp_path):
    # The trial's own figures (their drawing is checked in test_mission_trial); any bytes do here.
    pngs = [f for f in FIGURE_FILES if f.startswith("figures/")]
    assert sorted(f"figures/{name}" for name, _ in REPORT_FIGURES) == sorted(pngs)
    (tmp_path / "figures").mkdir()
    for i, name in enumerate(pngs):
        (tmp_path / name).write_bytes(b"\x89PNG fake %d" % i)
    summary = {"world": "lake", "planner": "informative", "platform": "kinematic", "seed": 1, "final_mse": 0.5}
    page = write_report(tmp_path, summary).read_text()
    assert "http://" not in page and "https://" not in page and "<script" not in page   # nothing fetched
    sources = re.findall(r'<img alt="([^"]+)" src="([^"]+)"', page)
    assert [name for name, _ in sources] == [name for name, _ in REPORT_FIGURES]
    for name, src in sources:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1]) == (tmp_path / "figures" / name).read_bytes()
    assert "<td>final MSE [m^2]</td><td>0.5</td>" in page


def test_report_escapes_what_it_shows():
    page = report_html({"world": "<lake>", "planner": "a&b"}, {})
    assert "&lt;lake&gt;" in page and "a&amp;b" in page and "<lake>" not in page


@pytest.mark.parametrize("key", ["final_nmse", "samples"])
def test_report_rows_come_from_the_summary(key):
    page = report_html({key: 7}, {})
    assert page.count("<tr>") == 1 and "<td>7</td>" in page
