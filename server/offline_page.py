"""A run as one self-contained HTML file: the 3D playback, the charts and the metrics.

The file needs no KDMR server and makes no request: the metrics and SVG charts are inline,
and the 3D playback is viser's standalone client page with the run's scene recording inside
(made by the dashboard layer, handed in as ``playback_html``), embedded through ``srcdoc``.
It opens from disk or from any static host.
"""

from __future__ import annotations

import json
from html import escape

from server.share_page import PLOTS, STYLE, metrics_table, plots_html
from server.store import StoredRun

#: The charts of the offline copy: the summary page's, the whole-system ZMP and the arm's.
OFFLINE_PLOTS = (*PLOTS,
                 ("whole-system ZMP x / half span [-]", ("zmp.x_norm",)),
                 ("whole-system ZMP y / half span [-]", ("zmp.y_norm",)),
                 ("whole-system ZMP x on the floor / half span [-]", ("zmp.x_floor_norm",)),
                 ("whole-system ZMP y on the floor / half span [-]", ("zmp.y_floor_norm",)),
                 ("traction: required / available friction, pitch and roll [-]",
                  ("pitch.traction_ratio", "roll.traction_ratio")),
                 ("end-effector x: desired and actual [m]", ("ee.x_des_m", "ee.x_m")),
                 ("motor 1 voltage [V]", ("motor.1_v",)))

_LAYOUT = """
body { max-width: none; margin: 0; display: flex; height: 100vh; }
#panel { width: 44rem; overflow-y: auto; padding: 1rem 1.5rem; box-sizing: border-box; }
#view { flex: 1; border: 0; height: 100vh; }
"""


def render_offline_page(run: StoredRun, playback_html: str) -> str:
    """The offline copy of ``run`` around ``playback_html`` (viser's standalone page)."""
    rid = escape(run.id)
    scenario = escape(json.dumps(run.scenario, indent=2))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>KDMR Tuner run {rid} (offline copy)</title><style>{STYLE}{_LAYOUT}</style></head>
<body>
<div id="panel">
<h1>KDMR Tuner run <code>{rid}</code></h1>
<p>offline copy &middot; preset <b>{escape(run.preset or "none")}</b> &middot; model version
{escape(run.model_version)} &middot; stored {escape(run.created_at.isoformat())}</p>
<h2>Metrics</h2>
{metrics_table(run.metrics)}
<h2>Curves</h2>
{plots_html(run.series, OFFLINE_PLOTS)}
<h2>Scenario</h2>
<pre>{scenario}</pre>
</div>
<iframe id="view" title="3D playback of run {rid}" srcdoc="{escape(playback_html, quote=True)}">
</iframe>
</body></html>
"""
