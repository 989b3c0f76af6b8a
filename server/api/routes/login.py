"""The dashboard's login: a form for the access token, which sets the session cookie."""

from __future__ import annotations

from urllib.parse import parse_qs

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from server.auth import COOKIE, Authenticator, login_page, safe_next

router = APIRouter(tags=["access"], include_in_schema=False)  # a browser form, not API
#: How long a login lasts [s].
SESSION_S = 30 * 24 * 3600


@router.get("/login", response_class=HTMLResponse)
def show_login(request: Request, next: str | None = None) -> HTMLResponse:  # noqa: A002
    """The login form (when the server wants a token); ``next`` is where to go after."""
    root = request.scope.get("root_path", "")
    return HTMLResponse(login_page(root, safe_next(root, next)))


@router.post("/login", response_class=HTMLResponse,
             responses={303: {"description": "logged in: the cookie is set; to `next`"},
                        401: {"content": {"text/html": {}}, "description": "a wrong token"}})
async def log_in(request: Request) -> Response:
    """Check the posted token; set the HttpOnly, SameSite cookie and go on, or say no."""
    root = request.scope.get("root_path", "")
    form = parse_qs((await request.body()).decode("utf-8", "replace"))
    token, target = (form.get("token") or [""])[0], safe_next(root, (form.get("next") or [""])[0])
    auth: Authenticator = request.app.state.auth
    if not auth.valid(token):
        return HTMLResponse(login_page(root, target, failed=True), status_code=401)
    answer = RedirectResponse(target, status_code=303)
    answer.set_cookie(COOKIE, token, max_age=SESSION_S, path=root or "/", httponly=True,
                      samesite="lax", secure=request.url.scheme == "https")
    return answer
