"""One browser's dashboard: its controls, worker, plots, scene, playback and sharing."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np
import viser

from kdmr_core.errors import KdmrError
from kdmr_core.run import RunResult
from kdmr_core.scenario import PRESETS, Scenario, ScenarioIn, resolve
from web.controls import CUSTOM_PRESET, Controls
from web.metrics_panel import metrics_html
from web.plots import Plots
from web.protocol import RunService
from web.scene import Frames, RobotScene
from web.worker import LatestWins

FRAME_S = 1 / 30  # playback frame period
PANELS_FIRST_S = 0.002  # lead of the panels' window over the scene's
#: The playback holds while a run is pending and for this long after a new result went out:
#: while the user tunes, the robot stands at the current instant of each new run, and the
#: browser spends its frames on the new curves and scene rather than on animation frames
#: queued ahead of them (without a GPU every 3D frame blocks the page for ~30 ms, and viser
#: keeps rendering for 250 ms after any scene change). It plays on once tuning pauses.
PLAYBACK_QUIET_S = 1.0


@dataclass
class Shown:
    """The run on screen and its id."""

    rid: str
    run: RunResult


class ClientSession:
    """Everything one client sees; every change re-runs the shared service (latest wins)."""

    def __init__(self, client: viser.ClientHandle, service: RunService,
                 scenario: Scenario) -> None:
        self.client = client
        self.service = service
        self.shown: Shown | None = None
        self.reference: RunResult | None = None
        self.notice = ""
        gui = client.gui
        gui.configure_theme(control_width="medium", show_share_button=False,
                            brand_color=(47, 84, 150))
        gui.main_panel.dock_right()
        self.status = gui.add_markdown("**starting…**")
        self.metrics = gui.add_html("")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Pause")
            self.time = gui.add_slider("t [s]", 0.0, scenario.duration_s, 0.01, 0.0)
            self.speed = gui.add_dropdown("speed", ("0.25x", "0.5x", "1x", "2x"),
                                          initial_value="1x")
            self.loop = gui.add_checkbox("loop", True)
        with gui.add_folder("Compare and share"):
            self.pin = gui.add_button("Pin as reference (A/B)")
            self.unpin = gui.add_button("Clear reference")
            self.share = gui.add_button("Share link")
            self.link = gui.add_text("link", "", disabled=True)
            self.yaml_link = gui.add_text("YAML", "", disabled=True,
                                          hint="the run's scenario for `kdmr run`")
        with gui.add_folder("Tuning"):
            self.controls = Controls(gui, scenario, self.request_run)
        self.plots = Plots(gui)
        self.scene = RobotScene(client)
        self.worker: LatestWins[ScenarioIn] = LatestWins(
            self._simulate, name=f"sim-{client.client_id}")
        self._playing = True
        self._t = 0.0
        self._quiet_until = 0.0  # time.monotonic() before which the playback holds
        self._stop = threading.Event()
        self._wire()
        self._player = threading.Thread(target=self._playback, daemon=True,
                                        name=f"play-{client.client_id}")
        self._player.start()
        self.request_run()

    # -- wiring ----------------------------------------------------------------------------
    def _wire(self) -> None:
        @self.play.on_click
        def _(_: viser.GuiEvent) -> None:
            self._playing = not self._playing
            self.play.label = "Pause" if self._playing else "Play"

        @self.time.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:  # the user scrubbed: stop and show that instant
                self._playing = False
                self.play.label = "Play"
                self._t = float(self.time.value)
                self._draw_frame()

        @self.pin.on_click
        def _(_: viser.GuiEvent) -> None:
            if self.shown is not None:
                self.reference = self.shown.run
                self._redraw_result()

        @self.unpin.on_click
        def _(_: viser.GuiEvent) -> None:
            self.reference = None
            self._redraw_result()

        @self.share.on_click
        def _(_: viser.GuiEvent) -> None:
            if self.shown is not None:
                self.link.value = self.share_link()
                base = self.link.value.split("/r/")[0]
                self.yaml_link.value = f"{base}/api/v1/runs/{self.shown.rid}/scenario.yaml"

        @self.controls.reset.on_click
        def _(_: viser.GuiEvent) -> None:
            name = self.controls.preset.value
            self.controls.load(resolve(ScenarioIn(preset=None if name == CUSTOM_PRESET
                                                  else name)))
            self.request_run()

        @self.controls.preset.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None and self.controls.preset.value in PRESETS:
                self.controls.load(resolve(ScenarioIn(preset=self.controls.preset.value)))
                self.request_run()

    # -- simulation ------------------------------------------------------------------------
    def request_run(self) -> None:
        """Queue a run of the scenario the controls show (superseded requests are dropped)."""
        self.status.content = "**running…**"
        self.worker.submit(self.controls.request())

    def _simulate(self, request: ScenarioIn) -> None:
        """Run and show ``request`` (worker thread); the playback then holds a while."""
        try:
            self._show_run(request)
        finally:
            self._quiet_until = time.monotonic() + PLAYBACK_QUIET_S

    def _show_run(self, request: ScenarioIn) -> None:
        """Re-run the shared service; send panels, then scene (or keep the last good run)."""
        start = time.perf_counter()
        try:
            rid, run = self.service.run(request)
        except (KdmrError, ValueError) as exc:  # ParameterError and pydantic errors alike
            kept = " — showing the last good result" if self.shown else ""
            self.status.content = f"**⚠ {exc}**{kept}"
            return
        elapsed_ms = 1000 * (time.perf_counter() - start)
        self.shown = Shown(rid, run)  # one reference swap: the playback thread reads it
        status = None
        if not self.worker.has_pending:
            note = f" · {self.notice}" if self.notice else ""
            if run.arm.metrics.status != "ok":  # shown as such, not as a good result
                note += f" · **⚠ arm {run.arm.metrics.status}**"
            status = f"**ready** · run `{rid}` · {elapsed_ms:.0f} ms{note}"
        frames = Frames.from_run(run)
        # Panels first, in a window of their own: viser's client applies a batch of GUI-only
        # messages at once, but holds a batch with scene messages for its next 3D frame,
        # which without a GPU blocks the page for tens of ms. The pause lets viser's sender
        # take the flushed window before the scene's atomic block starts (a block in
        # progress holds every message back, and the two windows would go out as one).
        with self.client.atomic():
            self._redraw_panels()
            if status is not None:
                self.status.content = status
        self.client.flush()
        time.sleep(PANELS_FIRST_S)
        with self.client.atomic():
            self.scene.set_run(frames)
            self._draw_frame()

    def share_link(self) -> str:
        """Store the run on screen; its link, with this client's camera and playback time."""
        assert self.shown is not None
        request = ScenarioIn.model_validate(self.shown.run.scenario.model_dump())
        url = self.service.share(request)
        cam = self.client.camera
        numbers = [*cam.position, *cam.look_at, self._t]
        return url + "?view=" + ",".join(f"{float(x):.4f}" for x in numbers)

    def show_stored(self, rid: str, view: str | None = None) -> bool:
        """Open stored run ``rid`` with its sliders (and ``view``) set; False if unknown."""
        found = self.service.stored_scenario(rid)
        if found is None:
            self.status.content = f"**⚠ no stored run `{rid}`**"
            return False
        scenario, version = found
        if view:
            numbers = [float(x) for x in view.split(",")]
            if len(numbers) == 7 and all(np.isfinite(numbers)):
                self.client.camera.position = tuple(numbers[0:3])
                self.client.camera.look_at = tuple(numbers[3:6])
                self._t, self._playing = max(numbers[6], 0.0), False
                self.play.label = "Play"
                self.time.value = min(round(self._t, 2), self.time.max)
        self.controls.load(scenario)
        self.request_run()
        if version != self.service_model_version():
            self.notice = (f"stored by model version {version}; re-run with version "
                           f"{self.service_model_version()}")
        return True

    def service_model_version(self) -> str:
        """Model version of the running service."""
        return str(getattr(self.service, "model_version", ""))

    def _redraw_panels(self) -> None:
        """Charts and metrics of the run on screen (and of the pinned reference)."""
        shown = self.shown
        if shown is None:
            return
        with self.client.atomic():
            self.plots.show(shown.run, self.reference)
            self.metrics.content = metrics_html(shown.run, self.reference)
            self.time.max = float(shown.run.t_s[-1])

    def _redraw_result(self) -> None:
        self._redraw_panels()
        self._draw_frame()

    # -- playback --------------------------------------------------------------------------
    def _draw_frame(self) -> None:
        frames = self.scene.frames
        if frames is None:
            return
        dt = float(frames.t_s[1] - frames.t_s[0])
        k = int(round(self._t / dt))
        with self.client.atomic():
            self.scene.show(k)

    def _quiet(self) -> bool:
        """True while a run is pending or its result has only just gone out."""
        return not self.worker.idle or time.monotonic() < self._quiet_until

    def _playback(self) -> None:
        speeds = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0}
        while not self._stop.wait(FRAME_S):
            frames = self.scene.frames
            if not self._playing or frames is None or self._quiet():
                continue
            end = float(frames.t_s[-1])
            self._t += FRAME_S * speeds.get(self.speed.value, 1.0)
            if self._t > end:
                if self.loop.value:
                    self._t = 0.0
                else:
                    self._t, self._playing = end, False
                    self.play.label = "Play"
            self.time.value = float(np.round(self._t, 2))
            self._draw_frame()

    def close(self) -> None:
        """Stop the playback and the worker threads."""
        self._stop.set()
        self.worker.stop()
