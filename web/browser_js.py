"""Small scripts the Study tab runs in its browser: picking a point, selecting a tab.

viser's GUI has no click events for plots and no way to choose a tab from Python. viser
itself runs JavaScript in the page (``RunJavascriptMessage``: how it installs plotly.js);
these scripts use the same message:

- :func:`pick_relay`: every Plotly figure's ``plotly_click`` writes the clicked point's
  ``customdata`` (a member's index, or ``best``) into the text input labelled ``label``, as
  typing would, so the pick reaches Python as an ordinary GUI update;
- :func:`select_tab`: clicks the tab named ``name`` (a study link opens on the Study tab),
  again while the page re-renders its tabs on load.
"""

from __future__ import annotations

import json

import viser
from viser import _messages

PICK_RELAY_JS = """(() => {
  const label = %LABEL%;
  const relay = (text) => {
    for (const el of document.querySelectorAll("label")) {
      if (el.textContent.trim() !== label) continue;
      const input = el.closest(".mantine-Flex-root")?.querySelector("input");
      if (!input) continue;
      const set = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
      set.call(input, text);
      input.dispatchEvent(new Event("input", {bubbles: true}));
      return;
    }
  };
  const attach = () => {
    for (const gd of document.querySelectorAll(".js-plotly-plot")) {
      if (gd.__kdmrPick || typeof gd.on !== "function") continue;
      gd.__kdmrPick = true;
      gd.on("plotly_click", (event) => {
        const point = event && event.points && event.points[0];
        if (point && point.customdata !== undefined && point.customdata !== null &&
            String(point.customdata) !== "-1") relay(String(point.customdata));
      });
    }
  };
  if (window.__kdmrPickTimer) clearInterval(window.__kdmrPickTimer);
  window.__kdmrPickTimer = setInterval(attach, 300);
})();"""

SELECT_TAB_JS = """(() => {
  const name = %NAME%;
  let tries = 0, held = 0;  // the page may re-render its tabs while it loads: hold on
  const timer = setInterval(() => {
    const tab = [...document.querySelectorAll("[role='tab']")].find(
      (t) => t.textContent.trim() === name);
    if (tab && tab.getAttribute("aria-selected") !== "true") {
      held = 0;  // a panel's tabs answer the pointer, not only click: send what a click does
      for (const kind of ["pointerdown", "mousedown", "pointerup", "mouseup", "click"]) {
        tab.dispatchEvent(new MouseEvent(kind, {bubbles: true}));
      }
    }
    else if (tab) held++;
    if (held > 5 || ++tries > 150) clearInterval(timer);
  }, 200);
})();"""


def run_javascript(client: viser.ClientHandle, source: str) -> None:
    """Run ``source`` in ``client``'s page (the message viser sends plotly.js with)."""
    client.gui._websock_interface.queue_message(  # noqa: SLF001 - viser has no public call
        _messages.RunJavascriptMessage(source=source))


def pick_relay(client: viser.ClientHandle, label: str) -> None:
    """Relay clicks on Plotly points into the text input labelled ``label``."""
    run_javascript(client, PICK_RELAY_JS.replace("%LABEL%", json.dumps(label)))


def select_tab(client: viser.ClientHandle, name: str) -> None:
    """Select the tab named ``name`` in ``client``'s page."""
    run_javascript(client, SELECT_TAB_JS.replace("%NAME%", json.dumps(name)))
