"""Named presets: the paper's weights (eq. 22, 23) and its scenarios (Fig. 5, Fig. 6).

A preset is a set of scenario fields, applied over the defaults and under the request.
"""

from __future__ import annotations

from typing import Any

#: Model 1, "fixed ZMP" (eq. 22): force cheap, torque dear.
MODEL1_Q = [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
MODEL1_R = [[3e-5, 0.0], [0.0, 1e2]]
#: Model 2, "relaxed ZMP" (eq. 23): force and torque equally cheap.
MODEL2_Q = MODEL1_Q
MODEL2_R = [[1e-5, 0.0], [0.0, 1e-5]]

#: name -> (what it is, the fields it sets).
PRESETS: dict[str, tuple[str, dict[str, Any]]] = {
    "paper-fig5": (
        "Both panels of Fig. 5 at once (the default scenario): Model 1 on pitch with a "
        "3.5 m/s step at 1 s, Model 2 on roll with a 1 m/s step at 1 s.",
        {},
    ),
    "fixed-zmp": (
        "Model 1 weights (eq. 22) on both axes: force cheap, torque dear; ZMP held at the "
        "pivot, velocity reverses first.",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R}, "roll": {"Q": MODEL1_Q, "R": MODEL1_R}},
    ),
    "relaxed-zmp": (
        "Model 2 weights (eq. 23) on both axes: force and torque equally cheap; no reverse "
        "action, the ZMP moves inside the polygon.",
        {"pitch": {"Q": MODEL2_Q, "R": MODEL2_R}, "roll": {"Q": MODEL2_Q, "R": MODEL2_R}},
    ),
    "paper-fig5-left": (
        "Fig. 5 left: Model 1 on the pitch axis, 3.5 m/s step at 1 s; roll at rest.",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R, "v_des": [[1.0, 3.5]]},
         "roll": {"v_des": []}, "duration_s": 6.0},
    ),
    "paper-fig5-right": (
        "Fig. 5 right: Model 2 on the roll axis, 1 m/s step at 1 s; pitch at rest.",
        {"roll": {"Q": MODEL2_Q, "R": MODEL2_R, "v_des": [[1.0, 1.0]]},
         "pitch": {"v_des": []}, "duration_s": 6.0},
    ),
    "paper-fig6": (
        "Fig. 6 experiment: fixed ZMP forward to 3.6 m/s, relaxed ZMP rotation at 0.8 m/s "
        "(at the arm); both commanded at 1 s and back to rest at 4 s (the paper gives no "
        "timing; these are our choice).",
        {"pitch": {"Q": MODEL1_Q, "R": MODEL1_R, "v_des": [[1.0, 3.6], [4.0, 0.0]]},
         "roll": {"Q": MODEL2_Q, "R": MODEL2_R, "v_des": [[1.0, 0.8], [4.0, 0.0]]},
         "duration_s": 8.0},
    ),
}
