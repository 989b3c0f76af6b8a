"""Bounds on every user-settable quantity, shared by the schema and the checks.

They keep a run's cost bounded and its numbers physical; each is written into the OpenAPI
schema (so /docs shows it) through :mod:`kdmr_core.scenario`.
"""

MASS_MAX_KG = 10_000.0
LENGTH_MAX_M = 10.0
G_MAX_MPS2 = 100.0
HALF_SPAN_MAX_M = 10.0
DURATION_MAX_S = 60.0
DT_MIN_S = 1e-4
DT_MAX_S = 0.1
SAMPLES_MAX = 600_000
BREAKPOINTS_MAX = 1_000
BREAKPOINT_TIME_MAX_S = 3_600.0
SPEED_MAX_MPS = 30.0
WEIGHT_ABS_MAX = 1e12
CCT_KP_MAX = 1e5
CCT_KV_MAX = 1e4
MISMATCH_MAX = 10.0
RESISTANCE_MAX_OHM = 100.0
TORQUE_CONSTANT_MAX_NMPA = 10.0
SUPPLY_MAX_V = 1000.0
CONTROL_RATE_MIN_HZ = 100.0
CONTROL_RATE_MAX_HZ = 10_000.0
