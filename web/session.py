"""One browser's dashboard: its panels, run worker, playback and sharing, wired together.

The parts talk through named methods: a control change asks for a run
(:meth:`ClientSession.request_run`), the worker hands back a result
(:meth:`ClientSession.show_result`) or a reason (:meth:`ClientSession.show_error`), and the
playback asks for frames (:meth:`ClientSession.draw_frame`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import viser

from kdmr_core import PRESETS, RunResult, Scenario, ScenarioIn, resolve
from web.controls import CUSTOM_PRESET, Controls
from web.design_panel import DesignPanel
from web.metrics_panel import metrics_html
from web.playback import Playback
from web.plots import Plots
from web.protocol import RunService, StudyService
from web.records import RecordPanel, markdown_text
from web.runner import RunWorker
from web.scene import Frames, RobotScene
from web.study_tab import StudyTab
from web.views import View

#: Lead of the panels' window over the scene's [s]: viser's client applies a batch of
#: GUI-only messages at once but holds a batch with scene messages for its next 3D frame, and
#: a block in progress holds every message back, so the pause lets the flushed panels go out
#: before the scene's atomic block starts.
PANELS_FIRST_S = 0.002


@dataclass(frozen=True)
class Shown:
    """The run on screen and its id."""

    rid: str
    run: RunResult


class ClientSession:
    """Everything one client sees; every change re-runs the shared service (latest wins)."""

    def __init__(self, client: viser.ClientHandle, service: RunService,
                 scenario: Scenario, start: bool = True, link_base: str | None = None,
                 studies: StudyService | None = None) -> None:
        self.client = client
        self.service = service
        self.shown: Shown | None = None
        self.reference: RunResult | None = None
        self.notice = ""
        #: The address this client's page was opened at (the base of its links); None: unknown.
        self.link_base = link_base
        gui = client.gui
        gui.configure_theme(control_width="medium", show_share_button=False,
                            brand_color=(47, 84, 150))
        gui.main_panel.dock_right()
        self.status = gui.add_markdown("**starting…**")
        self.metrics = gui.add_html("")
        self.worker = RunWorker(service, self.show_result, self.show_error,
                                name=f"sim-{client.client_id}")
        with gui.add_folder("Playback"):
            self.playback = Playback(gui, scenario.duration_s, self.draw_frame, self._held,
                                     f"play-{client.client_id}")
        with gui.add_folder("Compare and share"):
            self.pin = gui.add_button("Pin as reference (A/B)")
            self.unpin = gui.add_button("Clear reference")
            self.share = gui.add_button("Share link")
            self.offline = gui.add_button("Download offline copy",
                                          hint="one HTML file of this run: 3D playback, "
                                               "charts, metrics; opens with no server")
            self.link = gui.add_text("link", "", disabled=True)
            self.yaml_link = gui.add_text("YAML", "", disabled=True,
                                          hint="the run's scenario for `kdmr run`")
            self.gains_format = gui.add_dropdown(
                "gains format", service.gains_formats,
                initial_value="c" if "c" in service.gains_formats else service.gains_formats[0])
            self.download = gui.add_button(
                "Download gains", hint="the controller on screen: K continuous and discrete, "
                                       "Q, R, plant, arm gains (C header: u = K_d (x_d - x))")
        self.records = RecordPanel(gui, service, self._store_shown, link_base)
        with gui.add_folder("Tuning"):
            self.controls = Controls(gui, scenario, self.request_run, self.show_error)
        self.records.add_recent(gui)
        self.plots = Plots(gui)
        with self.plots.panel.add_tab("Design"):
            self.design = DesignPanel(gui)
        self.scene = RobotScene(client)
        # the Study tab (web/study_tab.py): only when the application runs studies
        self.study = StudyTab(self, studies) if studies is not None else None
        self.pin.on_click(lambda _: self.pin_reference(self.shown.run if self.shown else None))
        self.unpin.on_click(lambda _: self.pin_reference(None))
        self.share.on_click(lambda _: self.show_share_links())
        self.download.on_click(lambda _: self.download_gains())
        self.offline.on_click(lambda _: self.download_offline_copy())
        self.controls.reset.on_click(lambda _: self.load_preset(self.controls.preset.value))
        self.controls.preset.on_update(self._preset_chosen)
        self.playback.start()
        if start:  # else the caller asks for the first run (a shared one)
            self.request_run()

    # -- runs ------------------------------------------------------------------------------
    def request_run(self) -> None:
        """Queue a run of the scenario the controls show (superseded requests are dropped)."""
        self.status.content = "**running…**"
        self.worker.submit(self.controls.request())

    def show_result(self, rid: str, run: RunResult, elapsed_ms: float) -> None:
        """Show a new result: panels first, then the scene; the playback then holds a while."""
        try:
            self.shown = Shown(rid, run)  # one reference swap: the playback thread reads it
            name = self.records.show(rid)
            status = None
            if not self.worker.has_pending:
                note = f" · {self.notice}" if self.notice else ""
                note += f" · **{markdown_text(name)}**" if name else ""
                for part in ("pitch", "roll", "arm"):  # shown as such, not as a good result
                    stopped = getattr(run, part).metrics.status
                    if stopped != "ok":
                        note += f" · **⚠ {part} {stopped}**"
                status = f"**ready** · run `{rid}` · {elapsed_ms:.0f} ms{note}"
            frames = Frames.from_run(run)
            with self.client.atomic():
                self._redraw_panels()
                if status is not None:
                    self.status.content = status
            self.client.flush()
            time.sleep(PANELS_FIRST_S)
            with self.client.atomic():
                self.scene.set_run(frames)
                self.draw_frame(self.playback.t_s)
            if self.study is not None:
                self.study.run_shown()
        finally:
            self.playback.hold()

    def show_error(self, error: Exception) -> None:
        """A request could not run: say why and keep the last good result."""
        kept = " — showing the last good result" if self.shown else ""
        self.status.content = f"**⚠ {error}**{kept}"
        self.playback.hold()

    # -- presets, reference, sharing --------------------------------------------------------
    def load_preset(self, name: str) -> None:
        """Load a preset's values (or the defaults for the custom entry) and run them."""
        self.controls.load(resolve(ScenarioIn(preset=None if name == CUSTOM_PRESET else name)))
        self.request_run()

    def _preset_chosen(self, event: viser.GuiEvent) -> None:
        if event.client is not None and self.controls.preset.value in PRESETS:
            self.load_preset(self.controls.preset.value)

    def pin_reference(self, run: RunResult | None) -> None:
        """Overlay ``run`` on every chart and in the metrics (None clears it)."""
        self.reference = run
        self._redraw_panels()
        self.draw_frame(self.playback.t_s)
        if self.study is not None:
            self.study.run_shown()

    def show_share_links(self) -> None:
        """Store the run on screen and show its share and YAML links."""
        if self.shown is not None:
            self.link.value = self.share_link()
            base = self.link.value.split("/r/")[0]
            self.yaml_link.value = f"{base}/api/v1/runs/{self.shown.rid}/scenario.yaml"
            self.records.refresh_recent()

    def _store_shown(self) -> str | None:
        """Store the run on screen (if new) and show its links; its id, None if none."""
        if self.shown is None:
            return None
        self.show_share_links()
        return self.shown.rid

    def download_gains(self) -> None:
        """Send the controller on screen to this browser as a file in the chosen format."""
        if self.shown is None:
            return
        request = ScenarioIn.model_validate(self.shown.run.scenario.model_dump())
        name, content = self.service.gains_file(request, str(self.gains_format.value))
        self.client.send_file_download(name, content, save_immediately=True)

    def download_offline_copy(self) -> None:
        """Store the run on screen and send its offline copy to this browser as a file."""
        if self.shown is None:
            return
        self.show_share_links()  # stored now, and its link on screen
        rid = self.shown.rid
        self.offline.disabled = True
        try:
            page = self.service.offline_copy(rid)
            self.client.send_file_download(f"kdmr-run-{rid}.html", page.encode(),
                                           save_immediately=True)
        finally:
            self.offline.disabled = False

    def share_link(self) -> str:
        """Store the run on screen; its link, with this client's camera and playback time."""
        assert self.shown is not None
        request = ScenarioIn.model_validate(self.shown.run.scenario.model_dump())
        url = self.service.share(request, self.link_base)
        cam = self.client.camera
        view = View(tuple(cam.position), tuple(cam.look_at), self.playback.t_s)  # type: ignore[arg-type]
        return f"{url}?view={view.text()}"

    def show_stored(self, rid: str, view: str | None = None) -> bool:
        """Open stored run ``rid`` with its sliders (and ``view``) set; False if unknown."""
        found = self.service.stored_scenario(rid)
        if found is None:
            self.status.content = f"**⚠ no stored run `{rid}`**"
            return False
        scenario, version = found
        shared = View.parse(view) if view else None
        if shared is not None:
            self.client.camera.position = shared.position_m
            self.client.camera.look_at = shared.look_at_m
            self.playback.seek(shared.t_s)
        self.controls.load(scenario)
        self.request_run()
        if version != self.service.model_version:
            self.notice = (f"stored by model version {version}; re-run with version "
                           f"{self.service.model_version}")
        return True

    # -- drawing ---------------------------------------------------------------------------
    def _held(self) -> bool:
        """The playback holds while a run is pending or before the first is shown."""
        return self.worker.busy or self.scene.frames is None

    def _redraw_panels(self) -> None:
        """Charts and metrics of the run on screen (and of the pinned reference)."""
        shown = self.shown
        if shown is None:
            return
        with self.client.atomic():
            self.plots.show(shown.run, self.reference)
            self.design.show(shown.run, self.reference)
            self.metrics.content = metrics_html(shown.run, self.reference)
            self.playback.set_length(float(shown.run.t_s[-1]))

    def draw_frame(self, t_s: float) -> None:
        """Pose the scene at ``t_s`` (the playback's clock)."""
        frames = self.scene.frames
        if frames is None:
            return
        dt = float(frames.t_s[1] - frames.t_s[0])
        with self.client.atomic():
            self.scene.show(int(round(t_s / dt)))

    def close(self) -> None:
        """Stop the playback and the worker threads."""
        self.playback.close()
        self.worker.stop()
        if self.study is not None:
            self.study.close()
