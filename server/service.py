"""The one service behind the REST API and the dashboard.

``TunerService.run`` turns a scenario request into a result; ``create_run`` also stores it in
the run store (or returns the stored run with the same id). The ``/api/v1/runs`` routes and
the dashboard both call them, so they cannot disagree. A stored run is also a team record:
``update_run_meta`` names, annotates and tags it, ``delete_run`` deletes it (its id then
answers gone), ``recent_runs`` lists them filtered and sorted.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator, Mapping
from datetime import UTC, datetime

import numpy as np

from kdmr_core.bryson import BrysonLimits, bryson_weights, check_detectable
from kdmr_core.errors import KdmrError
from kdmr_core.lqr import design_axis
from kdmr_core.pendulum_equivalent import axis_plant
from kdmr_core.plant import Plant, linear_model
from kdmr_core.presets import PRESETS
from kdmr_core.run import MODEL_VERSION, RunResult, arm_model, run_scenario
from kdmr_core.scenario import (
    RUN_ID_PATTERN,
    AxisIn,
    Scenario,
    ScenarioIn,
    default_scenario,
    resolve,
    run_id,
)
from kdmr_core.urdf import robot_urdf
from server.admission import Admission, cores
from server.auth import share_key
from server.bodies import (
    csv_chunks,
    lqr_body,
    metrics_csv,
    result_parts,
    run_body,
)
from server.gains_export import (
    EXPORT_FORMATS,
    GainsFile,
    gains_file,
    scenario_gains_document,
)
from server.offline_page import render_offline_page
from server.records import RunRecords
from server.scenario_files import scenario_yaml
from server.schemas import (
    BrysonRequest,
    LqrRequest,
    LqrResponse,
    Preset,
    RunResponse,
)
from server.store import RunStore, StoredRun

#: Renders a run's 3D playback (its series, its plant) as a standalone HTML page.
PlaybackRenderer = Callable[[Mapping[str, np.ndarray], Plant], str]

#: The creation time of a result that is not stored (its body still has the field).
_NOT_STORED = datetime.fromtimestamp(0, UTC)


class TunerService(RunRecords):
    """Runs scenarios, stores them and designs gains; holds no per-request state.

    Args:
        store: where runs are kept (built by the composition root); None for a service
            that only runs and designs (``kdmr lqr``).
        public_url: base of share links (``--public-url``), e.g. ``https://kdmr.example.org``;
            None: each link is built from the address its reader used (``base`` of the
            methods that make links), else from ``fallback_url``.
        admission: the gate every simulation passes; default one slot a core, 16 waiting.
        fallback_url: base of links made without a request (no public URL, no reader's
            address), e.g. ``http://127.0.0.1:8000``.
        share_secret: the read-only keys' secret when they are on (``--share-keys``).
        playback: renders a run's 3D playback as a standalone page (the dashboard layer's
            :func:`web.offline.playback_html`, handed in by the composition root); None for
            a service without offline copies.
    """

    model_version = MODEL_VERSION
    gains_formats = tuple(EXPORT_FORMATS)

    def __init__(self, store: RunStore | None, public_url: str | None,
                 admission: Admission | None = None,
                 playback: PlaybackRenderer | None = None, fallback_url: str = "",
                 share_secret: bytes | None = None) -> None:
        self.store = store
        self.public_url = public_url.rstrip("/") if public_url else None
        self.fallback_url = fallback_url.rstrip("/")
        self.share_secret = share_secret
        self.admission = admission or Admission(cores(), 16)
        self.playback = playback

    @property
    def runs(self) -> RunStore:
        """The run store (a service built without one can run and design, not store)."""
        if self.store is None:
            raise KdmrError("this service has no run store")
        return self.store

    def run(self, request: ScenarioIn) -> tuple[str, RunResult]:
        """Resolve ``request``, run it, and return its id with the result (stores nothing).

        Waits for a simulation slot however long it takes (the dashboard calls this with at
        most one request of a client in flight).
        """
        scenario = resolve(request)
        with self.admission.slot(bounded=False):
            return run_id(scenario, MODEL_VERSION), run_scenario(scenario)

    def create_run(self, request: ScenarioIn, bounded: bool = True) -> StoredRun:
        """Resolve ``request`` and return its stored run, running and storing it if new."""
        return self.store_run(request, bounded)[0]

    def store_run(self, request: ScenarioIn, bounded: bool = True) -> tuple[StoredRun, bool]:
        """Resolve ``request``; its stored run, and whether this call ran and stored it.

        The id is content-addressed, so a stored run with the same id is the same run; it is
        returned as stored (first ``created_at`` and preset label) without running again.
        A new run waits for a simulation slot (see :class:`~server.admission.Admission`).

        Raises:
            ParameterError: a field broke a rule (also NumericalError).
            ServerBusyError: ``bounded`` and every slot and queue place is taken.
            StoreError: the store cannot be written (read-only, disk full) or read.
        """
        scenario = resolve(request)
        rid = run_id(scenario, MODEL_VERSION)
        stored = self.runs.get(rid)
        if stored is not None:
            return stored, False
        self.runs.check_writable()  # before spending a slot on a run it cannot keep
        with self.admission.slot(bounded):
            parts = result_parts(run_scenario(scenario))
        return self.runs.insert(rid, MODEL_VERSION, *parts)

    def run_body(self, request: ScenarioIn, output_hz: float | None = None,
                 base: str | None = None) -> RunResponse:
        """The body of ``POST /api/v1/runs`` (:meth:`post_body` without the flag)."""
        return self.post_body(request, output_hz, base)[0]

    def post_body(self, request: ScenarioIn, output_hz: float | None = None,
                  base: str | None = None) -> tuple[RunResponse, bool]:
        """:meth:`store_run` as a body, and whether the run is new (201) or was stored (200)."""
        stored, created = self.store_run(request)
        return self.stored_body(stored, output_hz, base), created


    def get_run(self, rid: str) -> StoredRun:
        """The stored run ``rid``.

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted (with when).
        """
        stored = self.runs.get(rid)
        if stored is None:
            raise self.runs.missing(rid)
        return stored

    def check_run(self, rid: str) -> None:
        """Raise unless run ``rid`` is stored (cheaper than reading it).

        Raises:
            RunNotFoundError: no run has this id.
            RunGoneError: it was deleted (with when).
        """
        if not self.runs.exists(rid):
            raise self.runs.missing(rid)

    def get_body(self, rid: str, output_hz: float | None = None,
                 base: str | None = None) -> RunResponse:
        """The body of ``GET /api/v1/runs/{id}``: the same as the POST that stored it."""
        return self.stored_body(self.get_run(rid), output_hz, base)

    def link_base(self, base: str | None = None) -> str:
        """The base of links: the public URL, else ``base`` (the reader's), else the fallback."""
        return self.public_url or (base.rstrip("/") if base else None) or self.fallback_url

    def share_url(self, rid: str, base: str | None = None) -> str:
        """Absolute link to the page of run ``rid`` (see :meth:`link_base`)."""
        return f"{self.link_base(base)}/r/{rid}"

    def read_only_url(self, rid: str, base: str | None = None) -> str | None:
        """The read-only link of run ``rid`` (opens it without a token); None if keys are off."""
        if self.share_secret is None:
            return None
        return f"{self.share_url(rid, base)}?key={share_key(self.share_secret, rid)}"

    def share(self, request: ScenarioIn, base: str | None = None) -> str:
        """Store the run of ``request`` (if new) and return its share link.

        Waits for a simulation slot: the dashboard's Share button calls it, with ``base`` the
        address its page was opened at.
        """
        return self.share_url(self.create_run(request, bounded=False).id, base)

    def stored_scenario(self, rid: str) -> tuple[Scenario, str] | None:
        """The full scenario of stored run ``rid`` and the model version that made it.

        None for an unknown or malformed id (a browser's localStorage can hold anything).
        """
        if not re.fullmatch(RUN_ID_PATTERN, rid):
            return None
        stored = self.runs.get(rid)
        if stored is None:
            return None
        return Scenario.model_validate(stored.scenario), stored.model_version

    def stored_body(self, run: StoredRun, output_hz: float | None = None,
                    base: str | None = None) -> RunResponse:
        """The body of a stored run, series decimated to at most ``output_hz``."""
        return run_body(run, self.share_url(run.id, base), output_hz,
                        self.read_only_url(run.id, base))

    def result_body(self, rid: str, result: RunResult) -> RunResponse:
        """The body a result would be stored and read back as (full rate; not stored)."""
        scenario, designs, metrics, series = result_parts(result)
        run = StoredRun(rid, MODEL_VERSION, _NOT_STORED, scenario, designs, metrics, series)
        return run_body(run, self.share_url(rid))

    def series_csv(self, rid: str) -> Iterator[str]:
        """The full-rate series of run ``rid`` as CSV text, in chunks (:func:`csv_chunks`).

        Raises:
            RunNotFoundError: no run has this id (raised here, before any text is made).
        """
        return csv_chunks(self.get_run(rid).series)

    def metrics_csv(self, rid: str) -> str:
        """The scalar metrics of run ``rid`` as CSV, columns named as the registry names them.

        Raises:
            RunNotFoundError: no run has this id.
        """
        return metrics_csv(self.get_run(rid).metrics)

    def offline_copy(self, rid: str) -> str:
        """Run ``rid`` as one self-contained HTML file (3D playback, charts, metrics).

        Raises:
            RunNotFoundError: no run has this id.
            KdmrError: this service has no playback renderer.
        """
        if self.playback is None:
            raise KdmrError("this server makes no offline copies (no playback renderer)")
        run = self.get_run(rid)
        plant = Scenario.model_validate(run.scenario).plant
        return render_offline_page(run, self.playback(run.series, plant))

    def scenario_yaml(self, rid: str) -> str:
        """The full scenario of run ``rid`` as YAML that ``kdmr run`` reads back.

        Raises:
            RunNotFoundError: no run has this id.
        """
        stored = self.get_run(rid)
        return scenario_yaml(
            Scenario.model_validate(stored.scenario),
            f"KDMR Tuner run {rid} (model version {stored.model_version})\n"
            f"re-run with: kdmr run kdmr-{rid}.yaml",
        )

    def gains(self, rid: str, fmt: str) -> GainsFile:
        """The controller of stored run ``rid`` exported as ``fmt`` (``EXPORT_FORMATS``).

        Raises:
            RunNotFoundError: no run has this id.
            ParameterError: an unknown format.
        """
        scenario = Scenario.model_validate(self.get_run(rid).scenario)
        return gains_file(scenario_gains_document(scenario), fmt, f"kdmr-gains-{rid}")

    def gains_file(self, request: ScenarioIn, fmt: str) -> tuple[str, bytes]:
        """File name and content of the controller of ``request``, exported as ``fmt``.

        The dashboard's download button calls it; the file is named after the run's id, the
        same file ``GET /api/v1/runs/{id}/gains.*`` gives once the run is stored.
        """
        scenario = resolve(request)
        rid = run_id(scenario, MODEL_VERSION)
        exported = gains_file(scenario_gains_document(scenario), fmt, f"kdmr-gains-{rid}")
        return exported.filename, exported.text.encode()

    def design(self, request: LqrRequest) -> LqrResponse:
        """An LQR design of one axis with its insight; missing fields take the defaults."""
        axis_in = AxisIn(Q=request.Q, R=request.R, control_rate_hz=request.control_rate_hz,
                         settling_band=request.settling_band)
        scenario = resolve(ScenarioIn(preset=request.preset, plant=request.plant,
                                      **{request.axis: axis_in}))
        spec = getattr(scenario, request.axis)
        plant = axis_plant(scenario.plant, request.axis, scenario.arm.arm_params)
        design = design_axis(plant, request.axis, spec.Q, spec.R, prefix="")
        return lqr_body(request.axis, design, plant, spec, prefix="")

    def design_bryson(self, request: BrysonRequest) -> LqrResponse:
        """The design of Bryson's weights from the request's limits (errors name them)."""
        axis_in = AxisIn(control_rate_hz=request.control_rate_hz,
                         settling_band=request.settling_band)
        scenario = resolve(ScenarioIn(plant=request.plant, **{request.axis: axis_in}))
        plant = axis_plant(scenario.plant, request.axis, scenario.arm.arm_params)
        limits = BrysonLimits(request.v_error_max_mps, request.phi_max_rad,
                              request.phi_dot_max_radps, request.f_max_n, request.tau_max_nm)
        A, _ = linear_model(plant, request.axis)
        check_detectable(limits, A)
        Q, R = bryson_weights(limits)
        spec = getattr(scenario, request.axis).model_copy(update={"Q": Q.tolist(),
                                                                  "R": R.tolist()})
        design = design_axis(plant, request.axis, spec.Q, spec.R, prefix="")
        return lqr_body(request.axis, design, plant, spec, prefix="")

    @staticmethod
    def robot_urdf() -> str:
        """The URDF of KDMR-1 from the model's own parameters (default plant's m_c)."""
        return robot_urdf(arm_model(), default_scenario().plant.m_c_kg)

    def warm_up(self) -> None:
        """Pay the one-off costs before the first request.

        That is the m_c calibration and loading (on a cold cache: compiling) the numba kernels
        with a short run.
        """
        self.defaults()
        self.run(ScenarioIn(duration_s=0.01))

    @staticmethod
    def presets() -> list[Preset]:
        """Every preset with its description and the fields it sets."""
        return [Preset(name=n, description=d, fields=f) for n, (d, f) in PRESETS.items()]

    @staticmethod
    def defaults() -> Scenario:
        """The full default scenario."""
        return default_scenario()
