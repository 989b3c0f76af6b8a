"""The dashboard: a viser server whose every browser gets its own :class:`ClientSession`."""

from __future__ import annotations

import threading

import viser

from kdmr_core import ScenarioIn, resolve
from web.protocol import RunService
from web.scene import CAMERA_LOOK_AT_M, CAMERA_POSITION_M
from web.session import ClientSession

#: localStorage key (under viser's prefix) through which a share page names its run.
RUN_KEY = "run"
VIEW_KEY = "view"
#: localStorage key where the page leaves the address it was opened at (links are built on it).
BASE_KEY = "base"


class Dashboard:
    """Per-client sessions on ``server``, all calling ``service``."""

    def __init__(self, server: viser.ViserServer, service: RunService) -> None:
        self.server = server
        self.service = service
        self.sessions: dict[int, ClientSession] = {}
        self._lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client: viser.ClientHandle) -> None:
        client.camera.position = CAMERA_POSITION_M
        client.camera.look_at = CAMERA_LOOK_AT_M
        base, rid, view = self._page_keys(client)  # before the first run: a shared one wins
        session = ClientSession(client, self.service, resolve(ScenarioIn(preset="paper-fig5")),
                                start=not rid)
        session.link_base = base
        with self._lock:
            self.sessions[client.client_id] = session
        if rid and not session.show_stored(rid, view):
            session.request_run()

    @staticmethod
    def _page_keys(client: viser.ClientHandle) -> tuple[str | None, str | None, str | None]:
        """What the page left in localStorage: its address, and a shared run and view.

        The run and view are removed once read (a reload opens the dashboard's default).
        """
        try:
            base = client.local_storage.get_item(BASE_KEY, timeout=15) or None
            rid = client.local_storage.get_item(RUN_KEY, timeout=15) or None
            view = client.local_storage.get_item(VIEW_KEY, timeout=15) if rid else None
        except (RuntimeError, TimeoutError):
            return None, None, None
        if rid:
            client.local_storage.remove_item(RUN_KEY)
            client.local_storage.remove_item(VIEW_KEY)
        return base, rid, view

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self._lock:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()
