"""report.html: a one-page summary of a run that opens offline (figures embedded as data URIs).

No script, stylesheet or image is fetched from anywhere: the page is one self-contained file.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path

from asvsim.core.io import atomic_write_text

#: The figures shown, in order, with their captions (files under figures/).
REPORT_FIGURES = (("mse.png", "Error (log axes, dotted: the flat map at the prior mean) and 95 % coverage"),
                  ("path.png", "Path, BV set and waypoints over the truth"),
                  ("prediction.png", "Predicted mean depth"),
                  ("variance.png", "Predictive standard deviation"),
                  ("truth.png", "Truth at its own resolution"))
#: summary.json keys shown in the table, with their labels (none of SUMMARY_VARYING: the same
#: seed and config give the same page).
REPORT_ROWS = (("world", "world"), ("planner", "planner"), ("platform", "platform"), ("seed", "seed"),
               ("samples", "samples"), ("pings", "pings"), ("dropouts", "dropouts"),
               ("final_mse", "final MSE [m^2]"), ("final_nmse", "final NMSE"),
               ("flat_prior_nmse", "NMSE of the flat prior map"), ("final_nlpd", "final NLPD"),
               ("final_coverage95", "final 95 % coverage"), ("distance_m", "distance [m]"),
               ("sim_time_s", "simulated time [s]"),
               ("reestimations", "re-estimations accepted"), ("replans", "re-plans"), ("n_bv", "BV points"),
               ("asvsim_version", "asvsim version"))

_STYLE = ("body{font-family:sans-serif;max-width:60em;margin:1em auto;color:#222}"
          "table{border-collapse:collapse}td{padding:2px 10px;border-bottom:1px solid #ddd}"
          "figure{margin:1em 0}img{max-width:100%}figcaption{font-size:90%;color:#555}")


def _value(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def report_html(summary: dict, figures: dict[str, bytes]) -> str:
    """The page for ``summary`` (summary.json's dict) and ``figures`` (file name -> PNG bytes)."""
    title = html.escape(f"{summary.get('world')} / {summary.get('planner')} / {summary.get('platform')} / "
                        f"seed {summary.get('seed')}")
    rows = "".join(f"<tr><td>{html.escape(label)}</td><td>{html.escape(_value(summary[key]))}</td></tr>"
                   for key, label in REPORT_ROWS if key in summary)
    shown = "".join(
        f'<figure><img alt="{html.escape(name)}" src="data:image/png;base64,'
        f'{base64.b64encode(figures[name]).decode("ascii")}"><figcaption>{html.escape(caption)}'
        "</figcaption></figure>"
        for name, caption in REPORT_FIGURES if name in figures)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{title}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{title}</h1><table>{rows}</table>{shown}"
            "<p>Watch it: <code>asvsim replay . --out replay.gif</code> in this folder.</p></body></html>\n")


def write_report(folder: str | Path, summary: dict) -> Path:
    """Write ``folder``/report.html from ``summary`` and the PNGs in ``folder``/figures."""
    folder = Path(folder)
    figures = {name: (folder / "figures" / name).read_bytes() for name, _ in REPORT_FIGURES
               if (folder / "figures" / name).is_file()}
    return atomic_write_text(folder / "report.html", report_html(summary, figures))
