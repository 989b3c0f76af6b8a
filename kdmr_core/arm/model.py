"""The 5-DOF arm of KDMR-1: kinematics and dynamics, eq. (4)-(8) (readable numpy reference).

Frames (docs/model.md, section 6). The base frame B is fixed to the platform, origin at the
shoulder S (the pendulum pivot), x forward, y left, z up; the platform translates and does not
rotate. Joint frame i is frame i-1 moved by the fixed offset ``offsets_m[i]`` and then rotated
by theta_i about its x (roll) or y (pitch) axis:

====== ====== ======================= =========================================
joint  axis   origin (in frame i-1)   link i
====== ====== ======================= =========================================
1      x      (-l1, 0, 0) from S       along +x to S (on the roll axis)
2      y      (l1, 0, 0): at S         along +z (vertical at theta2 = 0)
3      y      (0, 0, l2): the elbow    along +z (straight at theta3 = 0)
4      y      (0, 0, l3): the wrist W  along +x, the tool axis (perpendicular at theta4 = 0)
5      x      (l4, 0, 0)               along +x to the end-effector T at (l5, 0, 0)
====== ====== ======================= =========================================

So theta = 0 is the arm straight up with the tool pointing forward; the tool is level when
theta2 + theta3 + theta4 = 0. Link centres of mass are at the midpoints, the 6 kg payload is a
point mass at T (merged into body 5 for the dynamics). Each link's inertia tensor is diagonal in
its joint frame; by default every diagonal entry is Table 1's scalar I_i.

The dynamics are written in B, which accelerates with the platform: a base acceleration
``a_base`` acts on every body like gravity does, so G of eq. (4) is computed with the
effective field ``g_eff = (0, 0, -g) - a_base`` (the pseudo-forces -m a_base).
Drive inertias Jm and damping Bm (Table 1, output side) are *not* in M: the plant adds them
(``drive_matrix``), see :mod:`kdmr_core.arm.cct`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from kdmr_core.arm.params import ArmParams
from kdmr_core.arrays import frozen

N_JOINTS = 5
X_AXIS, Y_AXIS = 0, 1


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """A x b for 3-vectors (np.cross is much slower on tiny arrays, and this is the hot path)."""
    a0, a1, a2 = np.asarray(a, dtype=float).tolist()
    b0, b1, b2 = np.asarray(b, dtype=float).tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def axis_rotation(axis: int, angle_rad: float) -> np.ndarray:
    """Rotation matrix about the x (``axis=0``) or y (``axis=1``) axis."""
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    if axis == X_AXIS:
        return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class ArmModel:
    """Kinematic and inertial description of the serial chain (all arrays read-only).

    Attributes:
        axes: joint axis of each joint in its own frame, 0 = x (roll), 1 = y (pitch).
        offsets_m: (5, 3) origin of joint frame i in frame i-1 (frame 0 is B) [m].
        link_masses_kg: (5,) Table 1's m_i.
        link_coms_m: (5, 3) link centres of mass in their joint frames [m].
        link_inertias_kgm2: (5, 3, 3) link inertia tensors about their CoM, joint frame.
        payload_kg: point mass on the tool axis [kg].
        payload_offset_m: its distance beyond the end-effector T along the tool axis [m].
        tool_m: (3,) end-effector T in frame 5 [m].
        gear_ratio, drive_inertia_kgm2, drive_damping_nms: (5,) Table 1's n, Jm, Bm.
        theta_nominal_rad: (5,) the nominal posture (tool level, T 0.48 m above S).
    """

    axes: tuple[int, ...]
    offsets_m: np.ndarray
    link_masses_kg: np.ndarray
    link_coms_m: np.ndarray
    link_inertias_kgm2: np.ndarray
    payload_kg: float
    tool_m: np.ndarray
    gear_ratio: np.ndarray
    drive_inertia_kgm2: np.ndarray
    drive_damping_nms: np.ndarray
    theta_nominal_rad: np.ndarray
    payload_offset_m: float = 0.0
    params: ArmParams = field(default_factory=ArmParams, compare=False)

    @classmethod
    def from_params(cls, params: ArmParams | None = None,
                    inertia_diagonals_kgm2: np.ndarray | None = None) -> ArmModel:
        """The arm of docs/model.md from Table 1 (one source for dynamics and URDF).

        Args:
            params: Table 1, payload and nominal height (default: the paper's).
            inertia_diagonals_kgm2: optional (5, 3) principal inertias of each link in its
                joint frame; default ``I_i`` about every axis (Table 1 gives one scalar).
        """
        p = params or ArmParams()
        j = p.joints
        l1, l2, l3, l4, l5 = (x.link_length_m for x in j)
        offsets = np.array([[-l1, 0, 0], [l1, 0, 0], [0, 0, l2], [0, 0, l3], [l4, 0, 0]])
        coms = np.array([[l1 / 2, 0, 0], [0, 0, l2 / 2], [0, 0, l3 / 2], [l4 / 2, 0, 0],
                         [l5 / 2, 0, 0]])
        if inertia_diagonals_kgm2 is None:
            diag = np.array([[x.link_inertia_kgm2] * 3 for x in j])
        else:
            diag = np.asarray(inertia_diagonals_kgm2, dtype=float).reshape(5, 3)
        nominal = p.nominal
        t2, t3 = nominal.theta2_rad, nominal.theta3_rad
        return cls(
            axes=(X_AXIS, Y_AXIS, Y_AXIS, Y_AXIS, X_AXIS),
            offsets_m=frozen(offsets),
            link_masses_kg=frozen([x.link_mass_kg for x in j]),
            link_coms_m=frozen(coms),
            link_inertias_kgm2=frozen([np.diag(d) for d in diag]),
            payload_kg=float(p.payload_mass_kg),
            tool_m=frozen([l5, 0, 0]),
            gear_ratio=frozen([x.gear_ratio for x in j]),
            drive_inertia_kgm2=frozen([x.motor_inertia_kgm2 for x in j]),
            drive_damping_nms=frozen([x.motor_damping_nms for x in j]),
            theta_nominal_rad=frozen([0.0, t2, t3, -(t2 + t3), 0.0]),
            payload_offset_m=float(p.payload_offset_m),
            params=p,
        )

    # -- bodies as the dynamics see them: link 5 and the payload are one rigid body ----------
    @cached_property
    def payload_point_m(self) -> np.ndarray:
        """(3,) the payload's centre of mass in frame 5: T plus the offset along the tool."""
        return frozen(self.tool_m + np.array([self.payload_offset_m, 0.0, 0.0]))

    @cached_property
    def body_masses_kg(self) -> np.ndarray:
        """(5,) masses of the moving bodies, the payload merged into body 5."""
        m = np.array(self.link_masses_kg)
        m[4] += self.payload_kg
        return frozen(m)

    @cached_property
    def body_coms_m(self) -> np.ndarray:
        """(5, 3) body centres of mass in their joint frames."""
        c = np.array(self.link_coms_m)
        m5 = self.link_masses_kg[4]
        c[4] = (m5 * c[4] + self.payload_kg * self.payload_point_m) / (m5 + self.payload_kg)
        return frozen(c)

    @cached_property
    def body_inertias_kgm2(self) -> np.ndarray:
        """(5, 3, 3) body inertias about their CoM (parallel-axis theorem for body 5)."""
        inertia = np.array(self.link_inertias_kgm2)
        c5 = self.body_coms_m[4]
        for mass, point in ((self.link_masses_kg[4], self.link_coms_m[4]),
                            (self.payload_kg, self.payload_point_m)):
            d = point - c5
            inertia[4] += mass * (d @ d * np.eye(3) - np.outer(d, d))
        return frozen(inertia)

    # -- kinematics ----------------------------------------------------------------------------
    def frames(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rotations (5, 3, 3) and origins (5, 3) of the joint frames in B."""
        R = np.zeros((N_JOINTS, 3, 3))
        o = np.zeros((N_JOINTS, 3))
        R_prev, o_prev = np.eye(3), np.zeros(3)
        for i in range(N_JOINTS):
            o[i] = o_prev + R_prev @ self.offsets_m[i]
            R[i] = R_prev @ axis_rotation(self.axes[i], theta[i])
            R_prev, o_prev = R[i], o[i]
        return R, o

    def joint_axes(self, R: np.ndarray) -> np.ndarray:
        """(5, 3) unit joint axes z_i in B."""
        return np.array([R[i][:, self.axes[i]] for i in range(N_JOINTS)])

    def forward_kinematics(self, theta: np.ndarray) -> np.ndarray:
        """X = f(theta), eq. (5), (8): end-effector position in B [m]."""
        R, o = self.frames(np.asarray(theta, dtype=float))
        return o[4] + R[4] @ self.tool_m

    def point_jacobian(self, theta: np.ndarray, body: int, point_local: np.ndarray) -> np.ndarray:
        """3x5 Jacobian of a point fixed in body ``body`` (0-based) w.r.t. all joints."""
        return self.point_jacobians(theta, ((body, point_local),))[0]

    def point_jacobians(self, theta: np.ndarray,
                        points: Sequence[tuple[int, np.ndarray]]) -> list[np.ndarray]:
        """:meth:`point_jacobian` of each (body, point) at ``theta``, the frames built once."""
        R, o = self.frames(np.asarray(theta, dtype=float))
        z = self.joint_axes(R)
        out = []
        for body, point_local in points:
            p = o[body] + R[body] @ point_local
            J = np.zeros((3, N_JOINTS))
            for j in range(body + 1):
                J[:, j] = cross3(z[j], p - o[j])
            out.append(J)
        return out

    def jacobian(self, theta: np.ndarray) -> np.ndarray:
        """3x5 Jacobian of the end-effector position, eq. (6), over all five joints."""
        return self.point_jacobian(theta, 4, self.tool_m)

    def jacobian_cct(self, theta: np.ndarray) -> np.ndarray:
        """The square J of eq. (9): columns theta1..theta3 at the current theta4, theta5."""
        return self.jacobian(theta)[:, :3]

    def jacobian_dot(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """dJ/dt (3x5) of the end-effector Jacobian, analytically.

        Column j is ``z_j x (p - o_j)``; its rate is ``(w_j x z_j) x (p - o_j) +
        z_j x (p_dot - o_j_dot)`` with w_j the angular velocity of frame j.
        """
        theta = np.asarray(theta, dtype=float)
        qd = np.asarray(theta_dot, dtype=float)
        R, o = self.frames(theta)
        z = self.joint_axes(R)
        p = o[4] + R[4] @ self.tool_m
        w = np.cumsum(z * qd[:, None], axis=0)  # angular velocity of frame i
        o_dot = np.array([sum((cross3(z[j], o[i] - o[j]) * qd[j] for j in range(i)),
                              np.zeros(3)) for i in range(N_JOINTS)])
        p_dot = self.jacobian(theta) @ qd
        Jd = np.zeros((3, N_JOINTS))
        for j in range(N_JOINTS):
            z_dot = cross3(w[j], z[j])
            Jd[:, j] = cross3(z_dot, p - o[j]) + cross3(z[j], p_dot - o_dot[j])
        return Jd

    # -- dynamics ------------------------------------------------------------------------------
    def mass_matrix(self, theta: np.ndarray) -> np.ndarray:
        """M(theta) of eq. (4) from the body Jacobians: sum m Jv^T Jv + Jw^T I Jw."""
        theta = np.asarray(theta, dtype=float)
        R, o = self.frames(theta)
        z = self.joint_axes(R)
        M = np.zeros((N_JOINTS, N_JOINTS))
        for i in range(N_JOINTS):
            c = o[i] + R[i] @ self.body_coms_m[i]
            Jv = np.zeros((3, N_JOINTS))
            Jw = np.zeros((3, N_JOINTS))
            for j in range(i + 1):
                Jv[:, j] = cross3(z[j], c - o[j])
                Jw[:, j] = z[j]
            I_world = R[i] @ self.body_inertias_kgm2[i] @ R[i].T
            M += self.body_masses_kg[i] * Jv.T @ Jv + Jw.T @ I_world @ Jw
        return M

    def body_motion(self, theta: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray,
                    a0: np.ndarray) -> dict[str, np.ndarray]:
        """Forward Newton-Euler pass: each body's motion in B.

        Args:
            theta: joint angles (5,) [rad].
            theta_dot: joint rates (5,) [rad/s].
            theta_ddot: joint accelerations (5,) [rad/s^2].
            a0: acceleration given to the base origin [m/s^2]; ``a_base - g_vec`` turns the
                pass into one with gravity and base pseudo-forces.

        Returns:
            ``R`` (5,3,3), ``o`` (5,3), ``z`` (5,3), ``c`` CoM positions, ``c_ddot`` CoM
            accelerations (plus ``a0``), ``w``, ``w_dot`` angular velocity and acceleration.
        """
        qd, qdd = np.asarray(theta_dot, float), np.asarray(theta_ddot, float)
        R, o = self.frames(np.asarray(theta, dtype=float))
        z = self.joint_axes(R)
        c, c_dd = np.zeros((5, 3)), np.zeros((5, 3))
        w, w_d = np.zeros((5, 3)), np.zeros((5, 3))
        w_prev, wd_prev, a_prev, o_prev = np.zeros(3), np.zeros(3), np.asarray(a0, float), \
            np.zeros(3)
        for i in range(N_JOINTS):
            r = o[i] - o_prev
            a_o = a_prev + cross3(wd_prev, r) + cross3(w_prev, cross3(w_prev, r))
            w[i] = w_prev + z[i] * qd[i]
            w_d[i] = wd_prev + z[i] * qdd[i] + cross3(w_prev, z[i] * qd[i])
            c[i] = o[i] + R[i] @ self.body_coms_m[i]
            rc = c[i] - o[i]
            c_dd[i] = a_o + cross3(w_d[i], rc) + cross3(w[i], cross3(w[i], rc))
            w_prev, wd_prev, a_prev, o_prev = w[i], w_d[i], a_o, o[i]
        return {"R": R, "o": o, "z": z, "c": c, "c_ddot": c_dd, "w": w, "w_dot": w_d}

    def inverse_dynamics(self, theta: np.ndarray, theta_dot: np.ndarray,
                         theta_ddot: np.ndarray, a0: np.ndarray) -> np.ndarray:
        """Recursive Newton-Euler: M theta_ddot + V + G for base-origin acceleration ``a0``."""
        b = self.body_motion(theta, theta_dot, theta_ddot, a0)
        tau = np.zeros(N_JOINTS)
        F_next, N_next, o_next = np.zeros(3), np.zeros(3), None
        for i in reversed(range(N_JOINTS)):
            I_world = b["R"][i] @ self.body_inertias_kgm2[i] @ b["R"][i].T
            f = self.body_masses_kg[i] * b["c_ddot"][i]
            n = I_world @ b["w_dot"][i] + cross3(b["w"][i], I_world @ b["w"][i])
            N = n + cross3(b["c"][i] - b["o"][i], f) + N_next
            if o_next is not None:
                N = N + cross3(o_next - b["o"][i], F_next)
            F_next, N_next, o_next = f + F_next, N, b["o"][i]
            tau[i] = b["z"][i] @ N
        return tau

    def coriolis(self, theta: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """V(theta, theta_dot) of eq. (4): Coriolis and centrifugal torques [N m]."""
        return self.inverse_dynamics(theta, theta_dot, np.zeros(5), np.zeros(3))

    def gravity(self, theta: np.ndarray, g_mps2: float = 9.81,
                a_base_mps2: np.ndarray | None = None) -> np.ndarray:
        """G(theta) of eq. (4) with the base pseudo-forces: field ``(0,0,-g) - a_base``."""
        a_base = np.zeros(3) if a_base_mps2 is None else np.asarray(a_base_mps2, float)
        return self.inverse_dynamics(theta, np.zeros(5), np.zeros(5),
                                     a_base + np.array([0.0, 0.0, g_mps2]))

    def drive_matrix(self) -> np.ndarray:
        """diag(Jm): the drives' output inertia, added to M by the plant [kg m^2]."""
        return np.diag(self.drive_inertia_kgm2)

    def potential_energy(self, theta: np.ndarray, g_mps2: float = 9.81) -> float:
        """Gravitational potential energy of the bodies above the base plane [J]."""
        R, o = self.frames(np.asarray(theta, dtype=float))
        z = [o[i][2] + R[i][2] @ self.body_coms_m[i] for i in range(N_JOINTS)]
        return float(g_mps2 * self.body_masses_kg @ np.array(z))

    def com(self, theta: np.ndarray, bodies: slice = slice(1, 5)) -> np.ndarray:
        """Centre of mass of ``bodies`` (default: links 2..5 + payload, the pendulum) in B."""
        R, o = self.frames(np.asarray(theta, dtype=float))
        idx = range(N_JOINTS)[bodies]
        m = self.body_masses_kg[list(idx)]
        c = np.array([o[i] + R[i] @ self.body_coms_m[i] for i in idx])
        return m @ c / m.sum()
