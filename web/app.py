"""The dashboard: a viser server whose every browser gets its own :class:`ClientSession`."""

from __future__ import annotations

import hmac
import threading

import viser

from kdmr_core import ScenarioIn, resolve
from web.protocol import RunService, StudyService
from web.scene import CAMERA_LOOK_AT_M, CAMERA_POSITION_M
from web.session import ClientSession

#: localStorage key (under viser's prefix) through which a share page names its run.
RUN_KEY = "run"
VIEW_KEY = "view"
#: localStorage key where the page leaves the address it was opened at (links are built on it).
BASE_KEY = "base"
#: localStorage key through which a study's page (/s/{id}) names its study.
STUDY_KEY = "study"
#: localStorage key where the server's pages leave the gate's word (tokens on).
GATE_KEY = "gate"
#: What a client that did not come through the server's pages sees.
REFUSED = ("**This dashboard opens at the server's address** (with its token), not at this "
           "port. If you did, reload the page.")


class Dashboard:
    """Per-client sessions on ``server``, all calling ``service`` (and ``studies``).

    With ``gate`` (the server's tokens are on) a client gets a session only if its page left
    that word in localStorage: the pages are served behind the token, viser's own loopback
    port is not (``server.auth.Authenticator.dashboard_gate``).
    """

    def __init__(self, server: viser.ViserServer, service: RunService,
                 studies: StudyService | None = None, gate: str | None = None) -> None:
        self.server = server
        self.service = service
        self.studies = studies
        self.gate = gate
        self.sessions: dict[int, ClientSession] = {}
        self._lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: viser.ClientHandle) -> None:
        client.camera.position = CAMERA_POSITION_M
        client.camera.look_at = CAMERA_LOOK_AT_M
        if not self._admitted(client):
            client.gui.add_markdown(REFUSED)
            return
        base, rid, view, sid = self._page_keys(client)  # before the first run: shared wins
        session = ClientSession(client, self.service, resolve(ScenarioIn(preset="paper-fig5")),
                                start=not rid, link_base=base, studies=self.studies)
        with self._lock:
            self.sessions[client.client_id] = session
        if rid and not session.show_stored(rid, view):
            session.request_run()
        if sid and session.study is not None:  # a study's page (/s/{id})
            session.study.open(sid, load_best=True, select=True)

    def _admitted(self, client: viser.ClientHandle) -> bool:
        """Whether the client's page carries the gate's word (always, without a gate)."""
        if self.gate is None:
            return True
        try:
            word = client.local_storage.get_item(GATE_KEY, timeout=15) or ""
        except (RuntimeError, TimeoutError):
            return False
        return hmac.compare_digest(word.encode(), self.gate.encode())

    def _page_keys(self, client: viser.ClientHandle) -> tuple[str | None, ...]:
        """What the page left in localStorage: its address, a shared run and view, a study.

        The run, view and study are removed once read (a reload opens the default).
        """
        try:
            base = client.local_storage.get_item(BASE_KEY, timeout=15) or None
            rid = client.local_storage.get_item(RUN_KEY, timeout=15) or None
            view = client.local_storage.get_item(VIEW_KEY, timeout=15) if rid else None
            sid = client.local_storage.get_item(STUDY_KEY, timeout=15) or None \
                if not rid and self.studies is not None else None
        except (RuntimeError, TimeoutError):
            return None, None, None, None
        if rid:
            client.local_storage.remove_item(RUN_KEY)
            client.local_storage.remove_item(VIEW_KEY)
        if sid:
            client.local_storage.remove_item(STUDY_KEY)
        return base, rid, view, sid

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
