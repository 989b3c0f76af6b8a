"""Default plant parameters, derived rather than copied (docs/model.md, "Defaults").

* m_p and l come from the arm: the mass of links 2..5 plus the 6 kg payload, and the height of
  their centre of mass in the nominal posture (:mod:`kdmr_core.arm.params`).
* m_c is calibrated so that Model 1 (eq. 22) answering a 3.5 m/s step has a peak acceleration
  magnitude of 0.7 g, the figure Section III.B reports for Fig. 5.
"""

from __future__ import annotations

from functools import lru_cache

from scipy.optimize import brentq

from kdmr_core.arm.params import ArmParams
from kdmr_core.command import VelocityCommand
from kdmr_core.lqr import design_axis
from kdmr_core.metrics import AxisContext, peak_accel_g
from kdmr_core.plant import Plant
from kdmr_core.presets import MODEL1_Q, MODEL1_R
from kdmr_core.simulate import simulate_axis, time_grid

G_MPS2 = 9.81
#: Fig. 5 left: peak acceleration magnitude 0.7 g answering a 3.5 m/s step (Section III.B).
PAPER_PEAK_ACCEL_G = 0.7
PAPER_STEP_MPS = 3.5


def model1_peak_accel_g(plant: Plant, step_mps: float = PAPER_STEP_MPS) -> float:
    """Peak |dv/dt| / g of the pitch axis under Model 1 answering a step of ``step_mps``."""
    design = design_axis(plant, "pitch", MODEL1_Q, MODEL1_R)
    command = VelocityCommand.from_breakpoints([[0.0, step_mps]])
    response = simulate_axis(plant, "pitch", design, command, time_grid(3.0, 1e-3))
    return peak_accel_g(AxisContext(response, command, plant.g_mps2, plant.half_span_pitch_m))


def calibrate_cart_mass(m_p_kg: float, l_m: float, g_mps2: float = G_MPS2,
                        target_g: float = PAPER_PEAK_ACCEL_G) -> float:
    """m_c [kg] for which Model 1's peak acceleration magnitude equals ``target_g``.

    The peak is the reverse jolt at the step, ``|(B K)_11| v``, which falls as 1/m_c, so the
    root is unique; it is bracketed in [1, 10^4] kg and found by Brent's method.
    """

    def excess(m_c: float) -> float:
        plant = Plant(m_c_kg=m_c, m_p_kg=m_p_kg, l_m=l_m, g_mps2=g_mps2)
        return model1_peak_accel_g(plant) - target_g

    return float(brentq(excess, 1.0, 1e4, xtol=1e-9, rtol=1e-12))


@lru_cache(maxsize=1)
def default_plant() -> Plant:
    """The default plant: arm-derived m_p and l, m_c calibrated to the paper's 0.7 g."""
    arm = ArmParams()
    m_p, length = arm.pendulum_mass_kg, arm.pendulum_length_m
    return Plant(
        m_c_kg=calibrate_cart_mass(m_p, length),
        m_p_kg=m_p,
        l_m=length,
        g_mps2=G_MPS2,
    )
