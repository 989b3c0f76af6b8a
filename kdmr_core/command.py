"""Piecewise-constant velocity commands given as breakpoints ``[[t_s, v_mps], ...]``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from kdmr_core.errors import ParameterError


@dataclass(frozen=True)
class VelocityCommand:
    """v_des(t): zero before the first breakpoint, then each breakpoint's value until the next.

    Attributes:
        times_s: breakpoint times, strictly increasing, >= 0 [s].
        values_mps: commanded velocity from each breakpoint on [m/s].
    """

    times_s: tuple[float, ...]
    values_mps: tuple[float, ...]

    @classmethod
    def from_breakpoints(cls, points: Sequence[Sequence[float]],
                         field: str = "v_des") -> VelocityCommand:
        """Build and check a command; errors name ``field`` and the breakpoint index."""
        times: list[float] = []
        values: list[float] = []
        for i, point in enumerate(points):
            if len(point) != 2:
                raise ParameterError(f"{field}[{i}]", "must be a pair [t_s, v_mps]")
            t, v = float(point[0]), float(point[1])
            if not (np.isfinite(t) and np.isfinite(v)):
                raise ParameterError(f"{field}[{i}]", "must contain finite numbers")
            if t < 0:
                raise ParameterError(f"{field}[{i}]", f"time must be >= 0 s, got {t}")
            if times and t <= times[-1]:
                raise ParameterError(
                    f"{field}[{i}]",
                    f"times must increase strictly: {t} s follows {times[-1]} s",
                )
            times.append(t)
            values.append(v)
        return cls(tuple(times), tuple(values))

    def sample(self, t_s: np.ndarray) -> np.ndarray:
        """v_des at the instants ``t_s`` (right-continuous: a breakpoint applies at its time)."""
        idx = np.searchsorted(np.asarray(self.times_s), t_s, side="right") - 1
        values = np.concatenate([[0.0], self.values_mps])
        return values[idx + 1]

    def steps(self) -> list[tuple[float, float, float]]:
        """The changes of the command as (t_s, from_mps, to_mps), skipping non-changes."""
        out = []
        prev = 0.0
        for t, v in zip(self.times_s, self.values_mps, strict=True):
            if v != prev:
                out.append((t, prev, v))
            prev = v
        return out
