"""The playback of one client: a clock over the run on screen, and its controls.

A thread advances the clock at the chosen speed and asks for a frame; it holds while a run
is pending and for :data:`PLAYBACK_QUIET_S` after a new result went out, so that while the
user tunes the robot stands at the current instant of each new run and the browser spends
its frames on the new curves and scene (without a GPU every 3D frame blocks the page, and
viser keeps rendering for a while after any scene change; README, "Latency"). It plays on
once tuning pauses.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
import viser

FRAME_S = 1 / 30  # playback frame period [s]
PLAYBACK_QUIET_S = 1.0
SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0}


class Playback:
    """Play / pause, time, speed and loop controls and the clock behind them.

    Args:
        gui: where the controls go (inside the caller's folder).
        duration_s: initial length of the time slider [s].
        draw: called with the clock's time [s] whenever a frame should be shown.
        held: True while the clock must not run (a run pending, nothing shown yet).
        name: the thread's name (the thread runs from :meth:`start`).
    """

    def __init__(self, gui: viser.GuiApi, duration_s: float, draw: Callable[[float], None],
                 held: Callable[[], bool], name: str) -> None:
        self.button = gui.add_button("Pause")
        self.time = gui.add_slider("t [s]", 0.0, duration_s, 0.01, 0.0)
        self.speed = gui.add_dropdown("speed", tuple(SPEEDS), initial_value="1x")
        self.loop = gui.add_checkbox("loop", True)
        self._draw = draw
        self._held = held
        self.playing = True
        self.t_s = 0.0
        self.end_s = duration_s
        self._quiet_until = 0.0
        self._stop = threading.Event()
        self.button.on_click(lambda _: self.set_playing(not self.playing))
        self.time.on_update(self._scrubbed)
        self._thread = threading.Thread(target=self._run, daemon=True, name=name)

    def start(self) -> None:
        """Start the clock."""
        self._thread.start()

    def set_playing(self, playing: bool) -> None:
        """Play or pause; the button names what it would do next."""
        self.playing = playing
        self.button.label = "Pause" if playing else "Play"

    def seek(self, t_s: float) -> None:
        """Pause at ``t_s`` (a shared view's instant) and show it."""
        self.t_s = max(t_s, 0.0)
        self.set_playing(False)
        self.time.value = min(round(self.t_s, 2), self.time.max)

    def set_length(self, end_s: float) -> None:
        """A new run of ``end_s`` seconds is on screen."""
        self.end_s = end_s
        self.time.max = end_s

    def hold(self) -> None:
        """A new result just went out: hold for the quiet time."""
        self._quiet_until = time.monotonic() + PLAYBACK_QUIET_S

    def close(self) -> None:
        """Stop the clock's thread."""
        self._stop.set()

    def _scrubbed(self, event: viser.GuiEvent) -> None:
        if event.client is not None:  # the user moved the slider: stop and show that instant
            self.set_playing(False)
            self.t_s = float(self.time.value)
            self._draw(self.t_s)

    def _quiet(self) -> bool:
        return self._held() or time.monotonic() < self._quiet_until

    def _run(self) -> None:
        while not self._stop.wait(FRAME_S):
            if not self.playing or self._quiet():
                continue
            self.t_s += FRAME_S * SPEEDS.get(self.speed.value, 1.0)
            if self.t_s > self.end_s:
                if self.loop.value:
                    self.t_s = 0.0
                else:
                    self.t_s = self.end_s
                    self.set_playing(False)
            self.time.value = float(np.round(self.t_s, 2))
            self._draw(self.t_s)
