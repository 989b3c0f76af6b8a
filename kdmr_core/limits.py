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
#: Heights above the floor: the pivot and the cart's centre of mass (docs/model.md, 13).
HEIGHT_MAX_M = 10.0
#: Tyre-floor friction coefficient mu: above 0 (no traction at all is not a wheel), at most
#: 5 (racing slicks on a sticky surface reach ~2).
FRICTION_MIN = 0.01
FRICTION_MAX = 5.0
#: Actuator limits of an axis (docs/model.md, 15): >= 0 (0: the input is off), at most these.
FORCE_LIMIT_MAX_N = 1e6
TORQUE_LIMIT_MAX_NM = 1e6
DURATION_MAX_S = 60.0
DT_MIN_S = 1e-4
DT_MAX_S = 0.1
#: Most time steps (duration_s / dt_s) of one run: its cost and the size of its answer (19
#: series) grow with it. 60 s at 1 ms, or 6 s at 0.1 ms.
SAMPLES_MAX = 60_000
BREAKPOINTS_MAX = 1_000
BREAKPOINT_TIME_MAX_S = 3_600.0
SPEED_MAX_MPS = 30.0
WEIGHT_ABS_MAX = 1e12
#: Largest |entry| of a given gain K (N per m/s, N per rad, ...): far above any design here.
GAIN_ABS_MAX = 1e9
#: Longest preset name a request may carry.
PRESET_NAME_MAX = 64
#: The arm section (docs/model.md, sections 6-9).
CCT_KP_MAX = 1e5
CCT_KV_MAX = 1e4
MISMATCH_MAX = 10.0
RESISTANCE_MAX_OHM = 100.0
TORQUE_CONSTANT_MAX_NMPA = 10.0
SUPPLY_MAX_V = 1000.0
CONTROL_RATE_MIN_HZ = 100.0
CONTROL_RATE_MAX_HZ = 10_000.0
#: An axis' LQR controller rate (``pitch.control_rate_hz``): slower than 10 Hz the sampled
#: pendulum (6.2 rad/s open-loop) grows by e^0.6 a period and the discrete design is fragile.
AXIS_CONTROL_RATE_MIN_HZ = 10.0
#: Bryson's limits x give weights 1/x^2: within [1/WEIGHT_ABS_MAX, WEIGHT_ABS_MAX] for x in
#: [1e-6, 1e6] (in the states' and inputs' units).
BRYSON_LIMIT_MIN = WEIGHT_ABS_MAX ** -0.5
BRYSON_LIMIT_MAX = WEIGHT_ABS_MAX ** 0.5
#: Widest settling band of the step metrics, as a fraction of the step.
SETTLING_BAND_MAX = 0.5
#: Most CCT steps (duration_s x control_rate_hz) of one run: 60 s at 2 kHz.
CONTROL_STEPS_MAX = 120_000
#: The payload (docs/model.md, section 16): up to 20 kg, its centre of mass from 0.15 m before
#: to 0.2 m beyond the end-effector along the tool (a nominal posture exists over all of it).
PAYLOAD_MAX_KG = 20.0
PAYLOAD_OFFSET_MIN_M = -0.15
PAYLOAD_OFFSET_MAX_M = 0.2
