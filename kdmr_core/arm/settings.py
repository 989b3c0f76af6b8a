"""The arm section of a scenario: CCT and wrist gains, model mismatch, motors, control rate.

Declared once (:class:`ArmScenario`): its defaults are docs/model.md section 7's, the request
form ``ArmIn`` is derived from it (:func:`kdmr_core.fields.partial`), the controller reads it
directly, and the compiled kernel gets it packed by :func:`kdmr_core.arm.kernel_control.
controller_array`.
"""

from __future__ import annotations

from pydantic import Field

from kdmr_core import limits
from kdmr_core.arm.params import ArmParams
from kdmr_core.fields import CoreModel, quantity

#: Paper gains (Section III.A): X 200/20, Y 30/8, Z 30/7 [1/s^2], [1/s].
PAPER_KP = (200.0, 30.0, 30.0)
PAPER_KV = (20.0, 8.0, 7.0)

_KP = {"gt": 0.0, "le": limits.CCT_KP_MAX}
_KV = {"ge": 0.0, "le": limits.CCT_KV_MAX}
_SCALE = {"ge": 0.0, "le": limits.MISMATCH_MAX}


class ArmScenario(CoreModel):
    """The arm in the loop (docs/model.md, sections 6-9); every field has its default."""

    kp_x: float = quantity("CCT position gain, x, eq. (10)", "1/s^2", default=PAPER_KP[0], **_KP)
    kp_y: float = quantity("CCT position gain, y, eq. (10)", "1/s^2", default=PAPER_KP[1], **_KP)
    kp_z: float = quantity("CCT position gain, z, eq. (10)", "1/s^2", default=PAPER_KP[2], **_KP)
    kv_x: float = quantity("CCT velocity gain, x, eq. (10)", "1/s", default=PAPER_KV[0], **_KV)
    kv_y: float = quantity("CCT velocity gain, y, eq. (10)", "1/s", default=PAPER_KV[1], **_KV)
    kv_z: float = quantity("CCT velocity gain, z, eq. (10)", "1/s", default=PAPER_KV[2], **_KV)
    kp_wrist_pitch: float = quantity("tool-level PD position gain, joint 4", "1/s^2",
                                     default=400.0, **_KP)
    kp_wrist_roll: float = quantity("tool-level PD position gain, joint 5", "1/s^2",
                                    default=400.0, **_KP)
    kv_wrist_pitch: float = quantity("tool-level PD velocity gain, joint 4", "1/s",
                                     default=40.0, **_KV)
    kv_wrist_roll: float = quantity("tool-level PD velocity gain, joint 5", "1/s",
                                    default=40.0, **_KV)
    mismatch_m: float = quantity("controller's M^ = this x M, eq. (12) (1 = matched)", "-",
                                 default=1.0, gt=0.0, le=limits.MISMATCH_MAX)
    mismatch_v: float = quantity("controller's V^ = this x V", "-", default=1.0, **_SCALE)
    mismatch_g: float = quantity("controller's G^ = this x G", "-", default=1.0, **_SCALE)
    mismatch_drive: float = quantity("controller's Jm, Bm = this x Table 1's", "-",
                                     default=1.0, gt=0.0, le=limits.MISMATCH_MAX)
    motor_resistance_ohm: float = quantity(
        "motor terminal resistance Rm, eq. (17)", "ohm", default=1.16, gt=0.0,
        le=limits.RESISTANCE_MAX_OHM)
    motor_torque_constant_nmpa: float = quantity(
        "motor torque constant K_T, eq. (17)", "N m/A", default=0.0603, gt=0.0,
        le=limits.TORQUE_CONSTANT_MAX_NMPA)
    supply_v: float = quantity("supply voltage limit, flagged in the metrics", "V",
                               default=48.0, gt=0.0, le=limits.SUPPLY_MAX_V)
    saturate: bool = Field(default=False, strict=True, description="clip the voltages at the "
                                                                   "supply (else only flag them)")
    payload_kg: float = quantity(
        "payload on the tool (Table 1: 6 kg); plant.m_p_kg and plant.l_m follow from it "
        "unless the plant sets them", "kg", default=6.0, ge=0.0, le=limits.PAYLOAD_MAX_KG)
    payload_offset_m: float = quantity(
        "payload centre of mass beyond the end-effector along the tool axis", "m",
        default=0.0, ge=limits.PAYLOAD_OFFSET_MIN_M, le=limits.PAYLOAD_OFFSET_MAX_M)
    control_rate_hz: float = quantity(
        f"CCT loop rate: a whole multiple or a whole fraction of 1 / dt_s, at most "
        f"{limits.CONTROL_STEPS_MAX} integration steps in duration_s", "Hz", default=1000.0,
        ge=limits.CONTROL_RATE_MIN_HZ, le=limits.CONTROL_RATE_MAX_HZ)

    @property
    def arm_params(self) -> ArmParams:
        """The arm these settings carry: Table 1 with this payload."""
        return ArmParams(payload_mass_kg=self.payload_kg, payload_offset_m=self.payload_offset_m)

    @property
    def kp(self) -> tuple[float, float, float]:
        """CCT position gains (x, y, z) [1/s^2]."""
        return (self.kp_x, self.kp_y, self.kp_z)

    @property
    def kv(self) -> tuple[float, float, float]:
        """CCT velocity gains (x, y, z) [1/s]."""
        return (self.kv_x, self.kv_y, self.kv_z)

    @property
    def kp_wrist(self) -> tuple[float, float]:
        """Tool-level PD position gains (pitch: joint 4, roll: joint 5) [1/s^2]."""
        return (self.kp_wrist_pitch, self.kp_wrist_roll)

    @property
    def kv_wrist(self) -> tuple[float, float]:
        """Tool-level PD velocity gains (joint 4, joint 5) [1/s]."""
        return (self.kv_wrist_pitch, self.kv_wrist_roll)

    @property
    def mismatch(self) -> tuple[float, float, float, float]:
        """Scales of the controller's model (M^, V^, G^, drive) [-]."""
        return (self.mismatch_m, self.mismatch_v, self.mismatch_g, self.mismatch_drive)

    @property
    def control_dt_s(self) -> float:
        """Control period 1 / control_rate_hz [s]."""
        return 1.0 / self.control_rate_hz
