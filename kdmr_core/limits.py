"""Bounds on every user-settable quantity, shared by the schema and the checks.

They keep a run's cost bounded and its numbers physical; each is written into the OpenAPI
schema (so /docs shows it) through :mod:`kdmr_core.scenario`.

The lower bounds of the plant are physical too: a 1e-300 m pendulum is not a robot, and
parameters that span too many orders of magnitude make the Riccati solver lose accuracy.
"""

MASS_MIN_KG = 0.01
MASS_MAX_KG = 10_000.0
LENGTH_MIN_M = 0.01
LENGTH_MAX_M = 10.0
G_MIN_MPS2 = 0.1
G_MAX_MPS2 = 100.0
HALF_SPAN_MIN_M = 0.01
HALF_SPAN_MAX_M = 10.0
DURATION_MAX_S = 60.0
DT_MIN_S = 1e-4
DT_MAX_S = 0.1
#: Most time steps (duration_s / dt_s) of one run: its cost (~20 us a step and axis) and the
#: size of its answer (19 series) grow with it. 60 s at 1 ms, or 6 s at 0.1 ms.
SAMPLES_MAX = 60_000
BREAKPOINTS_MAX = 1_000
BREAKPOINT_TIME_MAX_S = 3_600.0
SPEED_MAX_MPS = 30.0
WEIGHT_ABS_MAX = 1e12
#: Longest preset name a request may carry.
PRESET_NAME_MAX = 64
