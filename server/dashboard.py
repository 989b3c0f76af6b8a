"""HTTP glue of the dashboard: its page at ``/`` and ``/r/{id}``, and a websocket proxy.

viser serves its client and websocket on a port of its own (bound to 127.0.0.1). So that one
URL opens everything, the API's port serves viser's self-contained ``index.html`` and relays
the websocket the page opens on the same path. A share page first writes the run id into the
browser's localStorage (viser's ``viser-user:`` namespace), where the dashboard reads it when
the client connects — viser's ClientHandle does not see the page URL.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from functools import cache
from importlib.resources import files

import websockets
from fastapi import APIRouter, Request, WebSocket
from fastapi.responses import HTMLResponse
from starlette.websockets import WebSocketDisconnect

_NUMBER = r"-?[0-9]+(\.[0-9]+)?(e-?[0-9]+)?"
#: A share link's view: camera position, look-at point [m] and playback time [s].
VIEW_PATTERN = rf"^{_NUMBER}(,{_NUMBER}){{6}}$"


#: Device pixel ratio of the 3D view when the browser renders WebGL in software.
SOFTWARE_GL_DPR = 0.5

#: First script of every dashboard page. Without a GPU (SwiftShader, llvmpipe) each 3D frame
#: blocks the page's main thread for its whole software render and read-back, and the charts
#: wait behind it (README, "Latency", has the figures). There, the view renders at
#: ``SOFTWARE_GL_DPR``
#: without MSAA, through viser's own ``fixedDpr`` URL option (read once when its client
#: starts) and the WebGL context attributes. A ``fixedDpr`` already in the URL is the user's
#: choice and wins.
RENDER_PROFILE_JS = """(() => {
  let renderer = "";
  try {
    const gl = document.createElement("canvas").getContext("webgl2");
    const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
    renderer = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
    const lose = gl && gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
  } catch (e) { renderer = ""; }
  const software = /swiftshader|llvmpipe|softpipe|software/i.test(renderer);
  const url = new URL(window.location.href);
  if (!software || url.searchParams.has("fixedDpr")) return;
  url.searchParams.set("fixedDpr", "%DPR%");
  window.history.replaceState(window.history.state, "", url);
  const getContext = HTMLCanvasElement.prototype.getContext;
  HTMLCanvasElement.prototype.getContext = function (kind, attrs) {
    if (kind === "webgl2" || kind === "webgl") attrs = Object.assign({}, attrs, {antialias: false});
    return getContext.call(this, kind, attrs);
  };
})();""".replace("%DPR%", str(SOFTWARE_GL_DPR))


#: viser's client moves the camera on arrow keys (and WASD/QE) from a ``document`` listener
#: that skips only text inputs, so adjusting a focused slider with the arrow keys also
#: swung the 3D view. This listener, registered before viser's, keeps key presses on a
#: slider to the slider (React has handled them by the time they bubble to ``document``).
SLIDER_KEYS_JS = """document.addEventListener("keydown", (event) => {
  const target = event.target;
  if (target instanceof Element && target.closest("[role='slider']")) {
    event.stopImmediatePropagation();
  }
});"""


#: The address the page was opened at (origin and the path the app is served under, without
#: a run's or a study's part), for the links the dashboard makes (viser's ClientHandle does
#: not see the page's URL, so it reads this from localStorage, as it reads a shared run).
LINK_BASE_JS = """localStorage.setItem("viser-user:base", window.location.origin +
  window.location.pathname.replace(/\\/(r|s)\\/[a-z2-7]{16}.*$/, "").replace(/\\/+$/, ""));"""


#: viser's client connects its websocket to the page's address without its trailing slash:
#: under a sub-path (``/kdmr/``) that is ``/kdmr``, which a proxy's usual ``location /kdmr/``
#: answers with a redirect a websocket cannot follow. Its documented ``?websocket=`` keeps the
#: slash; viser drops it from the address bar again once connected to this same host.
WEBSOCKET_SLASH_JS = """(() => {
  const page = window.location;
  const query = new URLSearchParams(page.search);
  if (page.pathname === "/" || !page.pathname.endsWith("/") || query.has("websocket")) return;
  query.set("websocket", (page.origin + page.pathname).replace(/^http/, "ws"));
  window.history.replaceState(null, "", page.pathname + "?" + query.toString() + page.hash);
})();"""


@cache
def client_html() -> str:
    """The built client page of viser, with our first scripts (render profile, keys, address)."""
    page = (files("viser") / "client" / "build" / "index.html").read_text(encoding="utf-8")
    first = f"{RENDER_PROFILE_JS}\n{SLIDER_KEYS_JS}\n{LINK_BASE_JS}\n{WEBSOCKET_SLASH_JS}"
    return page.replace("<head>", f"<head><script>{first}</script>", 1)


def page_for_run(rid: str, view: str | None = None, gate: str | None = None) -> str:
    """The client page, with a first script that names the run (and view) to open.

    ``rid`` and ``view`` must already be validated (run id pattern, ``VIEW_PATTERN``);
    ``gate`` is :attr:`server.auth.Authenticator.dashboard_gate` (None without tokens).
    """
    return _page_with({"run": rid, **({"view": view} if view else {})}, gate)


def page_for_study(study_id: str, gate: str | None = None) -> str:
    """The client page, with a first script that names the study to open (a valid id)."""
    return _page_with({"study": study_id}, gate)


def index_page(gate: str | None = None) -> str:
    """The client page at ``/`` (with the gate's word when tokens are on)."""
    return _page_with({}, gate)


def _page_with(items: dict[str, str], gate: str | None = None) -> str:
    items = {**items, **({"gate": gate} if gate else {})}
    if not items:
        return client_html()
    sets = "".join(f"localStorage.setItem({json.dumps('viser-user:' + k)}, {json.dumps(v)});"
                   for k, v in items.items())
    return client_html().replace("<head>", f"<head><script>{sets}</script>", 1)


def page_gate(app_state: object) -> str | None:
    """The gate's word of the app whose ``state`` this is (None without tokens)."""
    auth = getattr(app_state, "auth", None)
    return None if auth is None else auth.dashboard_gate


def dashboard_router() -> APIRouter:
    """Routes serving the dashboard page at ``/`` and relaying its websocket to viser.

    viser's port is read from ``app.state.viser_port``, set when the app starts. The share
    routes (``/r/{id}``, in ``api/routes/share.py``; ``/s/{id}``, in
    ``api/routes/studies.py``) serve :func:`page_for_run` and :func:`page_for_study`; their
    websockets are relayed here.
    """
    router = APIRouter(include_in_schema=False)

    @router.get("/")
    def index(request: Request) -> HTMLResponse:
        return HTMLResponse(index_page(page_gate(request.app.state)))

    @router.websocket("/")
    async def relay_root(ws: WebSocket) -> None:
        await relay(ws, ws.app.state.viser_port)

    @router.websocket("/r/{rid}")
    async def relay_shared(ws: WebSocket, rid: str) -> None:
        await relay(ws, ws.app.state.viser_port)

    @router.websocket("/s/{study_id}")
    async def relay_study(ws: WebSocket, study_id: str) -> None:
        await relay(ws, ws.app.state.viser_port)

    return router


async def relay(ws: WebSocket, port: int) -> None:
    """Pass frames both ways between the browser and viser, echoing viser's subprotocol."""
    offered = ws.scope.get("subprotocols", [])
    sub = next((p for p in offered if p.startswith("viser-v")), None)
    await ws.accept(subprotocol=sub)
    try:
        upstream = await websockets.connect(
            f"ws://127.0.0.1:{port}", subprotocols=[sub] if sub else None,  # type: ignore[list-item]
            max_size=None, compression=None, ping_interval=None)
    except OSError:
        await ws.close(code=1011)
        return

    async def down() -> None:
        async for message in upstream:
            if isinstance(message, bytes):
                await ws.send_bytes(message)
            else:
                await ws.send_text(message)

    async def up() -> None:
        while True:
            message = await ws.receive()
            if message["type"] == "websocket.disconnect":
                return
            if message.get("bytes") is not None:
                await upstream.send(message["bytes"])
            elif message.get("text") is not None:
                await upstream.send(message["text"])

    tasks = [asyncio.create_task(down()), asyncio.create_task(up())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, WebSocketDisconnect,
                                     websockets.ConnectionClosed, RuntimeError):
                await task
        await upstream.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect):
            await ws.close()
