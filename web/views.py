"""A share link's view: camera position, look-at point and playback instant."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class View:
    """Where a teammate's camera was and which instant the playback showed.

    Attributes:
        position_m: camera position in the world frame [m].
        look_at_m: the point it looks at [m].
        t_s: playback time [s].
    """

    position_m: tuple[float, float, float]
    look_at_m: tuple[float, float, float]
    t_s: float

    @classmethod
    def parse(cls, text: str) -> View | None:
        """The view of ``px,py,pz,lx,ly,lz,t_s``; None unless it is seven finite numbers."""
        try:
            numbers = [float(x) for x in text.split(",")]
        except ValueError:
            return None
        if len(numbers) != 7 or not all(np.isfinite(numbers)):
            return None
        p, look = numbers[0:3], numbers[3:6]
        return cls((p[0], p[1], p[2]), (look[0], look[1], look[2]), numbers[6])

    def text(self) -> str:
        """The ``view`` query value of a share link (the pattern the API checks)."""
        return ",".join(f"{float(x):.4f}" for x in (*self.position_m, *self.look_at_m,
                                                    self.t_s))
