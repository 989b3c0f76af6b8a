"""The share page escapes everything that comes from a run and shows what it has."""

from __future__ import annotations

from datetime import UTC, datetime
from html.parser import HTMLParser
from types import MappingProxyType

import numpy as np

from server.share_page import render_share_page
from server.store import StoredRun

HOSTILE = '<script>alert("x")</script>'


class Collector(HTMLParser):
    """Tags and text of a page, as a browser would parse them."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        self.tags.append(tag)

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def run_with(scenario: dict, metrics: dict, series: dict) -> StoredRun:
    return StoredRun("abcdefghijklmnop", "1", datetime(2025, 1, 2, tzinfo=UTC), scenario, {},
                     metrics, MappingProxyType(series))


def test_hostile_text_is_escaped() -> None:
    run = run_with({"preset": HOSTILE, "note": HOSTILE},
                   {HOSTILE: {HOSTILE: HOSTILE, "steps": []}}, {})
    page = Collector()
    page.feed(render_share_page(run, f'https://x.example/{HOSTILE}', key=HOSTILE))
    assert "script" not in page.tags
    assert sum(HOSTILE in t for t in page.text) >= 3  # preset, metric name/value, scenario


def test_page_plots_the_series_it_has() -> None:
    t = np.linspace(0, 1, 5001)
    series = {"t_s": t, "pitch.v_des_mps": t, "pitch.v_mps": t**2, "pitch.zmp_norm": -t}
    html = render_share_page(run_with({"preset": None}, {"pitch": {"peak_accel_g": 0.5}},
                                      series), "https://tools.example.org/kdmr")
    assert 'href="https://tools.example.org/kdmr/api/v1/runs/abcdefghijklmnop/series.csv"' in html
    assert html.count("<polyline") == 3  # roll series absent: no roll plots
    assert "<td>peak_accel_g</td><td>0.5</td>" in html


def test_a_runs_name_tags_and_notes_are_shown_escaped() -> None:
    from dataclasses import replace

    from server.store.runs import RunMeta

    run = replace(run_with({"preset": None}, {}, {}),
                  meta=RunMeta(name=HOSTILE, notes=f"line one\n{HOSTILE}", tags=("lab", "v2")))
    page = Collector()
    html = render_share_page(run, "https://x.example")
    page.feed(html)
    assert "script" not in page.tags
    assert sum(HOSTILE in t for t in page.text) >= 2  # name and notes, as text
    assert "<code>lab</code> <code>v2</code>" in html
