"""A design's insight (:mod:`kdmr_core.design_insight`) as the fields of an ``LqrResponse``."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from kdmr_core.design_insight import AxisInsight, DesignStep


def complex_pairs(values: object) -> list[tuple[float, float]]:
    """Complex numbers as sorted ``[re, im]`` pairs (the REST shape)."""
    return [(float(z.real), float(z.imag)) for z in np.sort_complex(np.asarray(values))]


def _db(values: object) -> list[float | None]:
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, float).tolist()]


def insight_fields(insight: AxisInsight, step: DesignStep) -> dict[str, Any]:
    """The insight fields of ``LqrResponse`` (plain data, validated by the model)."""
    responses = []
    for r in insight.loop_responses:
        responses.append({
            "input": r.input, "omega_radps": r.omega_radps.tolist(),
            "magnitude_db": _db(r.magnitude_db), "phase_deg": r.phase_deg.tolist(),
            "markers": [{"kind": m.kind, "omega_radps": m.omega_radps,
                         "magnitude_db": _db([m.magnitude_db])[0], "phase_deg": m.phase_deg}
                        for m in r.markers]})
    return {
        "poles": [p.to_dict() for p in insight.poles],
        "channel_zeros": [{"output": c.output, "input": c.input,
                           "zeros": complex_pairs(c.zeros),
                           "rhp_zeros": complex_pairs(c.rhp_zeros),
                           "poles": complex_pairs(c.poles),
                           "cancelled_at_origin": c.cancelled_at_origin}
                          for c in insight.channel_zeros],
        "margins": [m.to_dict() for m in insight.margins],
        "loop_response": responses,
        "step": step.to_dict(),
        "K_discrete": insight.discrete.K.tolist(),
        "dt_s": insight.discrete.dt_s,
        "discrete_poles": [p.to_dict() for p in insight.discrete_poles],
    }
