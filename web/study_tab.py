"""The Study tab: start a design study from the sliders, watch it fill in, pick a member.

One client's tab. The set-up form (:mod:`web.study_form`) turns the sliders into a study
spec; **Start study** hands it to the study service (Dask runs the members). While the study
runs a ticker asks for a refresh every :data:`REFRESH_S`; refreshes and redraws run on one
worker per client that always runs the newest request (:class:`web.worker.LatestWins`), never
on viser's event loop, so the 3D view and the sliders are never held up. A click on a plotted
member (relayed by :mod:`web.browser_js`), a member's index typed into **pick member**, or
**Load best** / **Load worst** load that member's scenario into the sliders and run it
like any slider change. Figures are Plotly (:mod:`web.study_figures`), made the first time a
study is shown, so a client that never opens one never loads plotly.js.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any

import viser

from kdmr_core import KdmrError, RunResult, ScenarioIn, resolve
from kdmr_core.metric_catalog import flat_metrics
from kdmr_core.run import result_metrics
from kdmr_core.study.members import member_request
from kdmr_core.study.paths import field_path
from kdmr_core.study.spec import StudyPlan, StudySpec, plan
from web.browser_js import pick_relay, select_tab
from web.protocol import StudyService
from web.study_data import MemberTable, axis_options
from web.study_envelope import ENVELOPE_MEMBERS, Envelopes, rerun
from web.study_form import StudyForm, path_value
from web.study_panels import StudyPanels
from web.worker import LatestWins

if TYPE_CHECKING:
    from web.session import ClientSession

#: Refresh period while a study runs [s] (the issue asks for at least two a second).
REFRESH_S = 0.25
#: Delay of the figures' redraw after a new run went out [s].
MARKS_AFTER_S = 0.3
FINAL = ("done", "cancelled", "failed", "interrupted")
PICK_LABEL = "pick member"


class StudyTab:
    """The Study tab of one client session (see the module docstring)."""

    def __init__(self, session: ClientSession, studies: StudyService) -> None:
        self.session = session
        self.studies = studies
        self.sid: str | None = None
        self.state: dict[str, Any] | None = None
        self.plan: StudyPlan | None = None
        self.table: MemberTable | None = None
        self._done_seen: tuple[int, str] | None = None
        self._traced: str | None = None
        self._load_best = False
        gui = session.client.gui
        self.tab = session.plots.panel.add_tab("Study")
        with self.tab:
            self.header = gui.add_markdown("*no study yet: choose one below and start it; "
                                           "the sliders are its base*")
            self.progress = gui.add_progress_bar(0.0, visible=False)
            self.counts = gui.add_markdown("")
            self.start = gui.add_button("Start study")
            self.cancel = gui.add_button("Cancel", visible=False, color="red")
            self.resume = gui.add_button("Resume", visible=False)
            self.share = gui.add_button("Share study", visible=False)
            self.link = gui.add_text("study link", "", disabled=True, visible=False)
            self.answer = gui.add_folder("Answer", visible=False)  # shown with a study
            with self.answer:
                self.x = gui.add_dropdown("x", axis_options(()))
                self.y = gui.add_dropdown("y", axis_options(()))
                self.pick = gui.add_text(PICK_LABEL, "", hint="click a member in a plot, or "
                                         "type its index and press Enter")
                self.best = gui.add_button("Load best", hint="the best feasible design (a "
                                           "robustness study: its base design)")
                self.worst = gui.add_button("Load worst", hint="the member with the worst "
                                            "value of y")
                self.panels = StudyPanels(gui)
            with gui.add_folder("Set up (the sliders are the base)"):
                self.form = StudyForm(gui, session.controls,
                                      lambda: resolve(session.controls.request()))
        self.envelopes = Envelopes(gui, session.plots.tabs)
        self.worker: LatestWins[str] = LatestWins(self._job,
                                                  name=f"study-{session.client.client_id}")
        self._stop = threading.Event()
        self._ticker = threading.Thread(target=self._tick, daemon=True,
                                        name=f"study-tick-{session.client.client_id}")
        self._ticker.start()
        self.start.on_click(lambda e: self.start_study())
        self.cancel.on_click(lambda e: self._call(self.studies.cancel))
        self.resume.on_click(lambda e: self._call(self.studies.resume))
        self.share.on_click(lambda e: self.show_link())
        self.best.on_click(lambda e: self.load("best"))
        self.worst.on_click(lambda e: self.load("worst"))
        self.pick.on_update(self._picked)
        for axis in (self.x, self.y):
            axis.on_update(lambda e: self.worker.submit("draw") if e.client else None)

    # -- starting and opening --------------------------------------------------------------
    def start_study(self) -> None:
        """Start the study the form describes, on the sliders' scenario."""
        try:
            spec = self.form.spec(self.session.controls.request())
            sid = self.studies.start(spec)
        except (KdmrError, ValueError, RuntimeError) as exc:
            self.header.content = f"**⚠ the study did not start:** {exc}"
            return
        self.open(sid, load_best=False)

    def open(self, sid: str, load_best: bool = True, select: bool = False) -> None:
        """Show study ``sid`` (a link: on the Study tab, then its best member)."""
        self.sid, self.state, self.plan, self.table = sid, None, None, None
        self._done_seen, self._load_best = None, load_best
        self.envelopes.clear()
        self.panels.note("")
        if select:
            select_tab(self.session.client, "Study")
        self.worker.submit("refresh")

    def show_link(self) -> None:
        """Show the study's link (``/s/{id}``)."""
        if self.sid is not None:
            self.link.value = self.studies.share_url(self.sid, self.session.link_base)
            self.link.visible = True

    def _call(self, action: Any) -> None:
        if self.sid is None:
            return
        try:
            action(self.sid)
        except (KdmrError, ValueError, RuntimeError) as exc:
            self.header.content = f"**⚠ {exc}**"
        self.worker.submit("refresh")

    # -- the worker ------------------------------------------------------------------------
    def _tick(self) -> None:
        while not self._stop.wait(REFRESH_S):
            state = self.state
            if self.sid is not None and (state is None or state["status"] not in FINAL):
                self.worker.submit("refresh")

    def _job(self, _what: str) -> None:
        self._refresh()  # cheap when nothing changed: one state read
        self.redraw()

    def _refresh(self) -> None:
        sid = self.sid
        if sid is None:
            return
        state = self.studies.state(sid)
        if state is None:
            self.header.content = f"**⚠ no study `{sid}`**"
            return
        if self.plan is None:
            try:
                self.plan = plan(StudySpec.model_validate(state["spec"]))
            except (KdmrError, ValueError) as exc:  # a spec this version cannot read
                self.header.content = f"study `{sid}` · {state['status']} · **⚠ {exc}**"
                self.sid = None
                return
            self._axes(self.plan)
            self.panels.ensure(self.session.client)
            pick_relay(self.session.client, PICK_LABEL)
            self.answer.visible = True
        self.state = state
        p = state["progress"]
        seen = (p["done"], state["status"])
        if seen != self._done_seen:
            self._done_seen = seen
            self.table = MemberTable.of(self.plan.paths, self.studies.members(sid),
                                        self.plan.spec.constraints,
                                        (p.path for p in self.plan.spec.parameters
                                         if p.scale == "log"))
        self._show_status(state)
        if self._load_best:  # a study's link: its best member, or its base while it runs
            self._load_best = False
            if state["status"] in FINAL:
                self.load("best")
            else:
                self.session.controls.load(resolve(self.plan.spec.base))
                self.session.request_run()
        if state["status"] in FINAL and self._traced != sid and self.plan.uncertain:
            self._traced = sid
            self._trace()

    def _axes(self, checked: StudyPlan) -> None:
        options = axis_options(checked.paths)
        x = checked.paths[0]
        if checked.objectives:
            y = checked.objectives[0].metric
        elif checked.spec.constraints:
            y = checked.spec.constraints[0].metric
        else:
            y = "arm.zmp_floor_margin_min_norm"
        self.x.options, self.y.options = options, options
        self.x.value, self.y.value = x, y

    def _show_status(self, state: dict[str, Any]) -> None:
        p, status = state["progress"], state["status"]
        eta = f" · ETA {state['eta_s']:.0f} s" if state.get("eta_s") is not None else ""
        failed = f" · {p['failed']} failed" if p["failed"] else ""
        why = ""
        table = self.table
        if table is not None and len(table) and not table.ran.any():
            why = f"\n\n**⚠ every member failed:** {table.failures()}"
        elif state.get("error"):
            why = f"\n\n**⚠ {state['error']}**"
        if status == "running" and p["done"] == 0:
            why += "\n\n*waiting for the cluster's first members (a first study starts its "\
                   "workers: a few seconds)*"
        if status in ("cancelled", "interrupted", "failed"):
            why += f"\n\n*{status}: showing the {p['done']} members it has; Resume runs the rest*"
        spec = state.get("spec") or {}
        kind = state["kind"] + (f" · gains {spec.get('gains', 'nominal')}"
                                if spec.get("uncertain") else "")
        with self.session.client.atomic():
            self.header.content = f"study `{state['id']}` · {status}"
            self.counts.content = (f"{kind} · {p['done']} / {p['total']} members"
                                   f"{failed} · {state['elapsed_s']:.1f} s{eta}{why}")
            self.progress.visible = True
            self.progress.value = 100.0 * p["done"] / max(1, p["total"])
            self.progress.animated = status in ("queued", "running")
            self.cancel.visible = status in ("queued", "running")
            self.resume.visible = status in ("cancelled", "interrupted", "failed")
            self.share.visible = True

    # -- drawing ---------------------------------------------------------------------------
    def redraw(self) -> None:
        """Redraw the figures (and the envelopes) from the members and the run on screen."""
        table, checked, state = self.table, self.plan, self.state
        if table is None or checked is None or state is None:
            return
        shown = self.session.shown
        marks = (self._mark(shown.run if shown else None), self._mark(self.session.reference))
        self.panels.draw(table, checked, state, self.x.value, self.y.value, *marks)
        self.envelopes.draw(shown.run if shown else None)

    def _mark(self, run: RunResult | None) -> tuple[float, float] | None:
        if run is None:
            return None
        metrics = flat_metrics(result_metrics(run))
        scenario = run.scenario.model_dump(mode="json")

        def value(name: str) -> float:
            if self.plan is not None and name in self.plan.paths:
                return path_value(scenario, field_path(name))
            v = metrics.get(name)
            ok = isinstance(v, int | float) and not isinstance(v, bool)
            return float(v) if ok else float("nan")  # type: ignore[arg-type]

        return value(self.x.value), value(self.y.value)

    def _trace(self) -> None:
        """Re-run the first members that ran: the envelopes' traces."""
        table, checked = self.table, self.plan
        if table is None or checked is None:
            return
        requests = [self._request(r["values"]) for r in table.rows
                    if r["status"] != "failed"][:ENVELOPE_MEMBERS]
        self.envelopes.compute(rerun(requests, self._run))

    def _run(self, request: object) -> RunResult | None:
        try:
            return self.session.service.run(request)[1]  # type: ignore[arg-type]
        except (KdmrError, ValueError):
            return None

    # -- picking ---------------------------------------------------------------------------
    def _request(self, values: list[float]) -> ScenarioIn:
        assert self.plan is not None
        return ScenarioIn.model_validate(member_request(
            self.plan.base_request, self.plan.base, self.plan.paths, values,
            self.plan.nominal_from))

    def _picked(self, event: viser.GuiEvent) -> None:
        text = self.pick.value.strip()
        if event.client is None or not text:
            return
        self.pick.value = ""
        self.load(text)

    def load(self, which: str) -> None:
        """Load ``best``, ``worst`` or member number ``which`` into the sliders and run it."""
        table, state = self.table, self.state
        if table is None or state is None:
            return
        if which == "best":
            chosen = state.get("best") or (state.get("pareto") or [None])[0] \
                or state.get("base_run")
            if chosen is not None and self.session.show_stored(chosen["run_id"]):
                self.panels.note(f"loaded the best design: run `{chosen['run_id']}`")
            return
        index = table.worst(self.y.value) if which == "worst" else \
            int(which) if which.isdigit() else None
        row = next((r for r in table.rows if r["index"] == index), None)
        if row is None:
            self.panels.note(f"⚠ no member {which!r} in this study")
            return
        try:  # a failed member's nominal design may itself be what failed
            scenario = resolve(self._request(row["values"]))
        except (KdmrError, ValueError) as exc:
            self.panels.note(f"⚠ member {index} cannot be loaded: {exc}")
            return
        self.session.controls.load(scenario)
        self.session.request_run()
        self.panels.note(f"loaded member {index} ({row['status']})")

    def run_shown(self) -> None:
        """A new run (or reference) is on screen: move its marks, once it is drawn.

        The marks wait :data:`MARKS_AFTER_S`, so that the browser draws the new run's charts
        and scene before it re-renders the figures.
        """
        if self.table is not None:
            timer = threading.Timer(MARKS_AFTER_S, self.worker.submit, args=("draw",))
            timer.daemon = True
            timer.start()

    def close(self) -> None:
        """Stop the ticker and the worker."""
        self._stop.set()
        self.worker.stop()
