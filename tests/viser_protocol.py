"""A minimal viser websocket client for protocol-level dashboard tests.

Speaks viser 1.1.1's wire format (see viser/infra/_infra.py): server frames are
``[u64 raw size][u64 compressed size][zstd msgpack][aligned raw buffers]``; client frames
are plain msgpack dicts. It records every GUI element and its latest props so a test can
find a slider by label, move it, and wait for the dashboard's answer.
"""

from __future__ import annotations

import time
from typing import Any

import msgspec
import viser
import zstandard
from viser import _messages
from websockets.sync.client import ClientConnection, connect


class ViserTestClient:
    """Connects like a browser, tracks GUI state, sends GUI updates."""

    def __init__(self, url: str, local_storage: dict[str, str] | None = None) -> None:
        # the page's localStorage (what a share page leaves there), empty at first by default
        self.local_storage: dict[str, str] = dict(local_storage or {})
        self.ws: ClientConnection = connect(
            url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None,  # type: ignore[list-item]
            # an unbounded queue: the reading thread never pauses, so the server's close frame
            # is read at once (a full queue left close() waiting its whole 10 s timeout)
            max_queue=None, open_timeout=30)
        self.gui: dict[str, dict[str, Any]] = {}  # uuid -> {"type", "label", "props", ...}
        self.scene_updates = 0
        self.uplot_updates = 0
        self.value_arrivals: dict[str, list[float]] = {}  # uuid -> monotonic arrival times
        self.text_arrivals: list[tuple[float, str]] = []  # (arrival, new text of an element)
        self.downloads: dict[str, dict[str, Any]] = {}  # transfer uuid -> filename, parts
        self._zstd = zstandard.ZstdDecompressor()
        camera = _messages.ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0), position=(-2.0, -2.0, 1.0), fov=1.0, near=0.01,
            far=100.0, image_height=800, image_width=1200, look_at=(0.0, 0.0, 0.3),
            up_direction=(0.0, 0.0, 1.0))
        self.send(camera)
        # the session reads the page's localStorage (answered in _handle) before it builds its
        # GUI: once a GUI element is here, nothing waits on this client between two pumps
        self.wait_for(lambda: self._replayed and bool(self.gui), timeout_s=60)

    _replayed = False

    def send(self, message: _messages.Message) -> None:
        """Send one client->server message."""
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _handle(self, msg: dict[str, Any]) -> None:
        kind = msg.get("type")
        if kind == "ReplayDoneMessage":
            self._replayed = True
        elif kind == "LocalStorageGetItemRequestMessage":  # answered as a browser answers
            self.send(_messages.LocalStorageGetItemResponseMessage(
                value=self.local_storage.get(msg["key"]), error=None,
                request_uuid=msg["request_uuid"]))
        elif kind == "LocalStorageSetItemMessage":
            self.local_storage[msg["key"]] = msg["value"]
        elif kind == "LocalStorageRemoveItemMessage":
            self.local_storage.pop(msg["key"], None)
        elif kind == "LocalStorageClearMessage":
            self.local_storage.clear()
        elif kind == "GuiComponentMessage" or (kind or "").startswith("Gui") and "props" in msg:
            props = msg.get("props", {})
            self.gui[msg["uuid"]] = {"type": kind, "label": props.get("label"),
                                     "props": dict(props), "value": msg.get("value")}
        elif kind == "GuiUpdateMessage" and msg["uuid"] in self.gui:
            entry = self.gui[msg["uuid"]]
            for key, value in msg["updates"].items():
                if key == "value":
                    entry["value"] = value
                    self.value_arrivals.setdefault(msg["uuid"], []).append(time.monotonic())
                else:
                    entry["props"][key] = value
                    if isinstance(value, str):
                        self.text_arrivals.append((time.monotonic(), value))
                if key == "data":
                    self.uplot_updates += 1
        elif kind == "SceneNodeUpdateMessage":
            self.scene_updates += 1
        elif kind == "FileTransferStartDownload":
            self.downloads[msg["transfer_uuid"]] = {"filename": msg["filename"],
                                                    "count": msg["part_count"], "parts": {}}
        elif kind == "FileTransferPart" and msg["transfer_uuid"] in self.downloads:
            self.downloads[msg["transfer_uuid"]]["parts"][msg["part_index"]] = msg["content"]

    def pump(self, timeout_s: float = 0.2) -> None:
        """Receive and apply whatever arrives within ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            try:
                frame = self.ws.recv(timeout=left)
            except TimeoutError:
                return
            assert isinstance(frame, bytes)
            raw_size = int.from_bytes(frame[0:8], "little")
            size = int.from_bytes(frame[8:16], "little")
            inner = self._zstd.decompress(frame[16:16 + size], max_output_size=raw_size)
            for msg in msgspec.msgpack.decode(inner)["messages"]:
                self._handle(msg)

    def wait_for(self, condition: Any, timeout_s: float = 60.0) -> None:
        """Pump messages until ``condition()`` holds."""
        deadline = time.monotonic() + timeout_s
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError("condition not met")
            self.pump(0.2)

    def find(self, label: str, nth: int = 0) -> str:
        """uuid of the ``nth`` element labelled ``label`` (creation order)."""
        hits = [u for u, e in self.gui.items() if e["label"] == label]
        return hits[nth]

    def markdown_with(self, text: str) -> str | None:
        """Content of the first markdown element that contains ``text``."""
        for e in self.gui.values():
            content = e["props"].get("_markdown") or e["props"].get("content") or ""
            if text in content:
                return content
        return None

    def html(self) -> str:
        """Content of the (one) HTML element: the metrics panel."""
        return next(e["props"]["content"] for e in self.gui.values()
                    if e["type"] == "GuiHtmlMessage")

    def set_value(self, uuid: str, value: Any) -> None:
        """Move an input as a user would."""
        self.send(_messages.GuiUpdateMessage(uuid=uuid, updates={"value": value}))

    def downloaded(self) -> dict[str, bytes]:
        """Files sent to this client for download, complete ones only: filename -> content."""
        return {d["filename"]: b"".join(d["parts"][i] for i in range(d["count"]))
                for d in self.downloads.values() if len(d["parts"]) == d["count"]}

    def close(self) -> None:
        """Close the connection."""
        self.ws.close()
