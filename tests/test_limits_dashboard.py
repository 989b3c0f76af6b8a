"""The dashboard's real-machine limits over its websocket, as a browser speaks to it.

The ZMP tab's floor and pivot-plane curves, the limit lines on the force chart, the nonlinear
overlay, and the wheel markers that show where the wheels slip; each control change runs the
same service the REST API does.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from typing import Any

import httpx
import pytest
from conftest import LiveServer
from viser_protocol import ViserTestClient

pytestmark = pytest.mark.server

READY = re.compile(r"\*\*ready\*\* · run `([a-z2-7]{16})`")


class SceneClient(ViserTestClient):
    """The protocol client, also recording which scene nodes were shown or hidden and their
    colours (as created, then every change)."""

    def __init__(self, url: str) -> None:
        self.visibility: list[tuple[str, bool]] = []
        self.colors: list[tuple[str, Any]] = []
        super().__init__(url)

    def _handle(self, msg: dict[str, Any]) -> None:
        kind = msg.get("type")
        if kind == "SetSceneNodeVisibilityMessage":
            self.visibility.append((msg["name"], msg["visible"]))
        elif kind == "SceneNodeUpdateMessage" and "color" in msg.get("updates", {}):
            self.colors.append((msg["name"], msg["updates"]["color"]))
        elif kind in ("CylinderMessage", "IcosphereMessage") and "color" in msg.get("props", {}):
            self.colors.append((msg["name"], msg["props"]["color"]))  # as created
        super()._handle(msg)

    def ready_id(self) -> str | None:
        m = READY.search(self.markdown_with("**ready**") or "")
        return m.group(1) if m else None

    def labels(self, title: str) -> list[str]:
        entry = next(e for e in self.gui.values()
                     if e["type"] == "GuiUplotMessage" and e["props"].get("title") == title)
        return [s.get("label") for s in entry["props"]["series"]]

    def rerun(self, label: str, value: Any, nth: int = 0) -> str:
        """Move a control and wait for the new run; its id."""
        before = self.ready_id()
        self.set_value(self.find(label, nth), value)
        self.wait_for(lambda: self.ready_id() not in (None, before))
        rid = self.ready_id()
        assert rid is not None
        return rid


@pytest.fixture()
def dash(live_server: LiveServer) -> Iterator[SceneClient]:
    client = SceneClient(live_server.url.replace("http://", "ws://") + "/")
    client.wait_for(lambda: client.ready_id() is not None)
    yield client
    client.close()


def test_the_zmp_tab_shows_the_floor_beside_the_pivot_plane(dash: SceneClient) -> None:
    for c in "xy":
        labels = dash.labels(f"ZMP {c}, normalized")
        assert {"whole system, floor", "linear model, floor", "whole system, pivot plane",
                "linear model, eq. (3)"} <= set(labels)
    assert "pitch: driven rear axle" in dash.labels("traction: required / available friction")


def test_a_force_limit_is_drawn_and_runs_like_rest(dash: SceneClient,
                                                   api: httpx.Client) -> None:
    assert "+f limit" not in dash.labels("pitch: cart force f")
    rid = dash.rerun("log10 f max [N]", 2.7, nth=0)  # pitch: 10^2.7 = 501 N
    dash.wait_for(lambda: "+f limit" in dash.labels("pitch: cart force f"))
    body = api.post("/api/v1/runs", json={"pitch": {"f_max_n": 10.0**2.7}}).json()
    assert body["id"] == rid
    assert body["metrics"]["pitch"]["saturated_time_s"] > 0
    assert f"{body['metrics']['pitch']['saturated_time_s']:.3f}" in dash.html()
    dash.rerun("log10 f max [N]", 5.0, nth=0)  # the right end: unlimited again
    dash.wait_for(lambda: "+f limit" not in dash.labels("pitch: cart force f"))


def test_the_nonlinear_pendulum_is_overlaid(dash: SceneClient, api: httpx.Client) -> None:
    rid = dash.rerun("nonlinear pendulum too", True, nth=1)  # roll
    dash.wait_for(lambda: "v nonlinear" in dash.labels("roll: velocity"))
    assert "v nonlinear" not in dash.labels("pitch: velocity")
    assert "nonlinear, floor" in dash.labels("ZMP y, normalized")
    body = api.post("/api/v1/runs", json={"roll": {"nonlinear": True}}).json()
    assert body["id"] == rid
    deviation = body["metrics"]["roll"]["nonlinear_zmp_deviation"]
    assert deviation is not None and math.isfinite(deviation)
    # every time chart spans the run: the series changed, so viser's client rebuilt the
    # charts, and an automatic x range was taken from the empty data of the rebuild (0-1 s
    # or 0-100 s on screen); the range is now sent with the data
    span = [0.0, float(body["scenario"]["duration_s"])]
    timed = [e["props"] for e in dash.gui.values() if e["type"] == "GuiUplotMessage"
             and e["props"]["axes"][0].get("label") == "t [s]"
             and "study" not in e["props"]["title"]]  # a study's envelopes: fixed series
    assert len(timed) >= 10
    for props in timed:
        x = props["scales"]["x"]
        assert (x["auto"], list(x["range"])) == (False, span), props["title"]


def test_the_wheels_turn_red_where_they_slip(dash: SceneClient, api: httpx.Client) -> None:
    """On a slippery floor (mu 0.2) Model 1's forward push needs ~3x the rear wheels'
    friction for about a second: the playback shows the driven pair's markers, red."""
    rid = dash.rerun("wheel friction μ [-]", 0.2)
    metrics = api.post("/api/v1/runs", json={"plant": {"wheel_friction": 0.2}}).json()
    assert metrics["id"] == rid and metrics["metrics"]["pitch"]["slip_time_s"] > 0.5
    dash.wait_for(lambda: ("/base/robot/slip_rear_left", True) in dash.visibility,
                  timeout_s=30)
    assert ("/base/robot/slip_rear_right", True) in dash.visibility
    red = [c for name, c in dash.colors if name == "/base/robot/slip_rear_left"]
    assert red and tuple(red[-1]) in ((224, 49, 49), (245, 159, 0))


def test_a_pendulum_that_falls_under_its_limits_is_flagged(dash: SceneClient,
                                                            api: httpx.Client) -> None:
    """100 N and 1 N m cannot catch the Fig. 5 stop (tests/test_limits_run.py): the status
    line says the pitch loop stopped, as the REST run's pitch.status does."""
    dash.rerun("log10 f max [N]", 2.0, nth=0)
    rid = dash.rerun("log10 τ max [N·m]", 0.0, nth=0)
    body = api.post("/api/v1/runs", json={"pitch": {"f_max_n": 100.0, "tau_max_nm": 1.0}},
                    params={"output_hz": 1}).json()
    assert body["id"] == rid
    stopped = body["metrics"]["pitch"]["status"]
    assert stopped.startswith("stopped at t = ")
    assert body["metrics"]["pitch"]["steady_state_error_mps"] is None
    assert f"⚠ pitch {stopped}" in (dash.markdown_with("**ready**") or "")
