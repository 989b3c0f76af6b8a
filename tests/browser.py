"""Headless Debian Chromium driven by Playwright (never Playwright's own browser download)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager

from playwright.sync_api import Error as PlaywrightError
from playwright.sync_api import Locator, Page, sync_playwright

CHROMIUM = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]
READY = re.compile(r"ready · run ([a-z2-7]{16}) · (\d+) ms")


@contextmanager
def browser_pages(n: int = 1) -> Iterator[list[Page]]:
    """``n`` pages of one headless Chromium, each in its own context (own localStorage)."""
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        try:
            pages = [browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
                     for _ in range(n)]
            yield pages
        finally:
            browser.close()


def ready_run(page: Page, timeout_ms: float = 90_000, not_id: str | None = None) -> str:
    """Wait until the status says ready with a run id (other than ``not_id``); return it.

    The id is the one the page showed when the wait ended (read again afterwards, a next
    run already under way would have replaced the status).
    """
    found = page.wait_for_function(
        """([pattern, notId]) => {
            const m = document.body.innerText.match(new RegExp(pattern));
            return m !== null && m[1] !== notId ? m[1] : null;
        }""",
        arg=[READY.pattern, not_id], timeout=timeout_ms).json_value()
    assert isinstance(found, str) and found != not_id
    return found


def slider_input(page: Page, label: str, nth: int = 0):  # type: ignore[no-untyped-def]
    """The number box beside the ``nth`` slider labelled ``label``."""
    uid = page.get_by_text(label, exact=True).nth(nth).get_attribute("for")
    root = page.locator(f"[id='{uid}']")
    return root.locator('xpath=ancestor::div[.//input[not(@type="hidden")]][1]').locator(
        "input:not([type=hidden])").first


def slider_input_by_label(page: Page, label: str):  # type: ignore[no-untyped-def]
    """The input in the row a label heads (viser's text boxes get their own ids)."""
    row = page.locator("label", has_text=label).filter(has_text=label).first
    return row.locator("xpath=ancestor::div[contains(@class, 'mantine-Flex-root')][1]//input").first


def slider_thumb(page: Page, label: str, nth: int = 0):  # type: ignore[no-untyped-def]
    """The draggable thumb (ARIA role slider) of the ``nth`` slider labelled ``label``."""
    uid = page.get_by_text(label, exact=True).nth(nth).get_attribute("for")
    return page.locator(f"[id='{uid}']").get_by_role("slider")


def set_slider(page: Page, label: str, value: float, nth: int = 0) -> None:
    """Type ``value`` into a slider's number box and commit it, as a user would."""
    box = slider_input(page, label, nth)
    box.fill(f"{value:g}")
    box.press("Enter")


def metric(page: Page, row: str, column: int = 0) -> str:
    """Text of a metrics-table cell: ``row`` label, ``column`` 0 = pitch, 1 = roll."""
    cells = page.locator("tr", has=page.get_by_text(row, exact=True)).first.locator("td")
    return cells.nth(1 + column).inner_text()


def view_canvas(page: Page) -> dict:
    """The 3D view's canvas: CSS and drawing-buffer widths, MSAA, and the page URL."""
    return page.evaluate("""() => {
        const c = document.querySelector("canvas[data-engine^='three.js']");
        const attrs = c.getContext("webgl2").getContextAttributes();
        return {cssWidth: c.clientWidth, width: c.width, antialias: attrs.antialias,
                url: location.href};
    }""")


def share(page: Page) -> str:
    """Press Share link; the new link the panel shows."""
    box = slider_input_by_label(page, "link")
    old = box.input_value()
    page.get_by_role("button", name="Share link").click()
    page.wait_for_function("([el, old]) => el.value.includes('/r/') && el.value !== old",
                           arg=[box.element_handle(), old])
    return box.input_value()


def scroll_to(locator: Locator, attempts: int = 5) -> None:
    """Scroll ``locator`` into view; a chart the dashboard redraws meanwhile is found again.

    uPlot charts are re-created on a refresh, so the element found can be detached before
    it is scrolled to; the locator is then resolved anew.
    """
    for attempt in range(attempts):
        try:
            locator.scroll_into_view_if_needed()
            return
        except PlaywrightError as exc:
            if "not attached" not in str(exc) or attempt == attempts - 1:
                raise

