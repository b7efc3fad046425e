"""Quadcopter of Sec. 6.1: 12 states, four rotor thrusts, sampling period 0.01 s.

State (12, SI units), the paper's ordering::

    0 x  1 y  2 z      position in the world frame (m), z up
    3 vx 4 vy 5 vz     velocity in the world frame (m/s)
    6 roll 7 pitch 8 yaw   ZYX Euler angles (rad), R = Rz(yaw) Ry(pitch) Rx(roll)
    9 p 10 q 11 r      body angular rates (rad/s); equal to the Euler rates at hover

Input (4): the **absolute** rotor thrusts ``T_1..T_4`` in N, each in ``[0, max_thrust_n]``
(the input set ``U = [0, T_max]^4`` that the paper samples from). Hover needs
``T_i = m g / 4``. Rotors in "+" configuration at distance ``arm_length_m``: 1 on +x (front),
2 on +y (left), 3 on -x, 4 on -y; rotors 1 and 3 spin clockwise seen from above, 2 and 4
counter-clockwise, so the torques are::

    tau_roll  = l (T_2 - T_4)
    tau_pitch = l (T_3 - T_1)
    tau_yaw   = k (T_1 - T_2 + T_3 - T_4)     (k = yaw_torque_coefficient_m)

Models (``model=``):

``"nonlinear"``
    Newton-Euler rigid body: ``m dv/dt = R e_z sum(T) - m g e_z``,
    ``I dw/dt = tau - w x I w``; the attitude is integrated as a unit quaternion (no gimbal-lock
    singularity) with classic RK4 over one step (thrusts held constant), then returned as Euler
    angles.
``"linear"``
    Linearization about hover (any position, zero velocity/attitude/rates, ``T_i = m g / 4``),
    discretized exactly for a zero-order hold with ``scipy.linalg.expm``:
    ``x_{t+1} = A_d x_t + B_d (u_t - u_hover)``. The action is still the absolute thrust; the
    hover offset is a constant term, so the map from absolute thrust to state is affine.

Both models ignore aerodynamic drag and ground contact (leaving the workspace ends an episode
in the env).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.dynamics._validation import PositiveParams
from safe_deepc_gym.dynamics.model import RobotModel

QUADCOPTER_MODELS: tuple[str, ...] = ("linear", "nonlinear")
STATE_NAMES: tuple[str, ...] = (
    "x", "y", "z", "vx", "vy", "vz", "roll", "pitch", "yaw", "p", "q", "r",
)  # fmt: skip


@dataclass(frozen=True)
class QuadcopterParams(PositiveParams):
    """Physical parameters of a small (0.5 kg, 0.34 m rotor-to-rotor) quadcopter.

    Attributes
    ----------
    dt_s : float
        Sampling period in s (paper: 0.01 s).
    mass_kg : float
        Mass in kg.
    gravity_m_s2 : float
        Gravitational acceleration in m/s^2.
    arm_length_m : float
        Distance from the center of mass to each rotor axis, in m.
    inertia_xx_kg_m2, inertia_yy_kg_m2, inertia_zz_kg_m2 : float
        Principal moments of inertia (diagonal inertia) in kg m^2.
    yaw_torque_coefficient_m : float
        Reaction (drag) torque per unit thrust, in N m / N = m.
    max_thrust_n : float
        Thrust limit per rotor in N; default ``m g / 2`` (thrust-to-weight ratio 2, so hover
        sits in the middle of ``[0, max_thrust_n]``).
    """

    dt_s: float = 0.01
    mass_kg: float = 0.5
    gravity_m_s2: float = 9.81
    arm_length_m: float = 0.17
    inertia_xx_kg_m2: float = 3.2e-3
    inertia_yy_kg_m2: float = 3.2e-3
    inertia_zz_kg_m2: float = 5.5e-3
    yaw_torque_coefficient_m: float = 0.016
    max_thrust_n: float = 0.5 * 0.5 * 9.81

    def __post_init__(self) -> None:
        super().__post_init__()
        if 4.0 * self.max_thrust_n <= self.mass_kg * self.gravity_m_s2:
            raise ValueError(
                f"QuadcopterParams.max_thrust_n={self.max_thrust_n!r} N cannot hover a "
                f"{self.mass_kg} kg quadcopter (needs > m g / 4 = "
                f"{self.mass_kg * self.gravity_m_s2 / 4:.4g} N per rotor); raise max_thrust_n."
            )

    @property
    def hover_thrust_n(self) -> float:
        """Thrust per rotor that balances gravity, ``m g / 4`` in N."""
        return 0.25 * self.mass_kg * self.gravity_m_s2


def hover_linearization(params: QuadcopterParams) -> tuple[FloatArray, FloatArray]:
    """Continuous-time hover linearization ``dx/dt = A x + B (u - u_hover)``.

    Parameters
    ----------
    params : QuadcopterParams
        Physical parameters.

    Returns
    -------
    A : numpy.ndarray, shape (12, 12)
    B : numpy.ndarray, shape (12, 4)
    """
    g, m = params.gravity_m_s2, params.mass_kg
    arm, k = params.arm_length_m, params.yaw_torque_coefficient_m
    ixx, iyy, izz = params.inertia_xx_kg_m2, params.inertia_yy_kg_m2, params.inertia_zz_kg_m2
    a = np.zeros((12, 12))
    a[0, 3] = a[1, 4] = a[2, 5] = 1.0
    a[3, 7] = g  # x'' = g pitch
    a[4, 6] = -g  # y'' = -g roll
    a[6, 9] = a[7, 10] = a[8, 11] = 1.0
    b = np.zeros((12, 4))
    b[5, :] = 1.0 / m
    b[9, :] = np.array([0.0, arm, 0.0, -arm]) / ixx
    b[10, :] = np.array([-arm, 0.0, arm, 0.0]) / iyy
    b[11, :] = np.array([k, -k, k, -k]) / izz
    return a, b


def zoh_discretize(a: FloatArray, b: FloatArray, dt_s: float) -> tuple[FloatArray, FloatArray]:
    """Exact zero-order-hold discretization: ``expm([[A, B], [0, 0]] dt)``."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = scipy.linalg.expm(big * dt_s)
    return e[:n, :n].copy(), e[:n, n:].copy()


def euler_to_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion ``(w, x, y, z)`` of ZYX Euler angles (rad)."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def quaternion_to_euler(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """ZYX Euler angles ``(roll, pitch, yaw)`` in rad of a unit quaternion ``(w, x, y, z)``."""
    s = 2.0 * (w * y - z * x)
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    return (
        math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        math.asin(s),
        math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    )


class Quadcopter(RobotModel):
    """Quadcopter model, linear or nonlinear (see the module docstring).

    Parameters
    ----------
    params : QuadcopterParams, optional
        Physical parameters.
    model : {"linear", "nonlinear"}
        Which model :meth:`step` integrates.

    Raises
    ------
    ValueError
        If ``model`` is not one of :data:`QUADCOPTER_MODELS`.
    """

    state_dim = 12
    input_dim = 4

    def __init__(self, params: QuadcopterParams | None = None, model: str = "nonlinear") -> None:
        if model not in QUADCOPTER_MODELS:
            raise ValueError(
                f"unknown quadcopter dynamics {model!r}; use one of {list(QUADCOPTER_MODELS)}."
            )
        p = params if params is not None else QuadcopterParams()
        self.params = p
        self.model = model
        self.dt = float(p.dt_s)
        self.hover_thrust_n = p.hover_thrust_n
        a, b = hover_linearization(p)
        self.A_c, self.B_c = a, b
        self.A_d, self.B_d = zoh_discretize(a, b, p.dt_s)
        # B_d (u - u_hover) = B_d u + offset
        self._offset = -self.B_d @ np.full(4, self.hover_thrust_n)
        # cached python floats for the nonlinear right-hand side
        self._m_inv = 1.0 / p.mass_kg
        self._g = p.gravity_m_s2
        self._l = p.arm_length_m
        self._k = p.yaw_torque_coefficient_m
        self._ixx, self._iyy, self._izz = p.inertia_xx_kg_m2, p.inertia_yy_kg_m2, p.inertia_zz_kg_m2
        self._linear = model == "linear"

    def hover_state(self, position: Sequence[float]) -> FloatArray:
        """Hover equilibrium at ``position`` (m): zero velocity, attitude and rates."""
        s = np.zeros(12)
        s[:3] = np.asarray(position, dtype=np.float64)
        return s

    def step_list(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        """Float-list variant of :meth:`step` (used by the envs)."""
        if self._linear:
            return self._step_linear(state, u)
        return self._step_nonlinear(state, u)

    def _step_linear(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        x = self.A_d @ np.asarray(state, dtype=np.float64)
        x += self.B_d @ np.asarray(u, dtype=np.float64)
        x += self._offset
        return x.tolist()

    def _step_nonlinear(self, state: Sequence[float], u: Sequence[float]) -> list[float]:
        t1, t2, t3, t4 = u[0], u[1], u[2], u[3]
        m_inv, g = self._m_inv, self._g
        ixx, iyy, izz = self._ixx, self._iyy, self._izz
        acc = (t1 + t2 + t3 + t4) * m_inv  # specific thrust, m/s^2
        # angular accelerations from the torques (constant over the step)
        tp = self._l * (t2 - t4) / ixx
        tq = self._l * (t3 - t1) / iyy
        tr = self._k * (t1 - t2 + t3 - t4) / izz
        cxx, cyy, czz = (iyy - izz) / ixx, (izz - ixx) / iyy, (ixx - iyy) / izz

        px, py, pz, vx, vy, vz = state[0], state[1], state[2], state[3], state[4], state[5]
        qw, qx, qy, qz = euler_to_quaternion(state[6], state[7], state[8])
        wp, wq, wr = state[9], state[10], state[11]

        def deriv(vx, vy, vz, qw, qx, qy, qz, wp, wq, wr):  # noqa: ANN001, ANN202
            return (
                vx,
                vy,
                vz,
                acc * 2.0 * (qx * qz + qw * qy),
                acc * 2.0 * (qy * qz - qw * qx),
                acc * (1.0 - 2.0 * (qx * qx + qy * qy)) - g,
                0.5 * (-qx * wp - qy * wq - qz * wr),
                0.5 * (qw * wp + qy * wr - qz * wq),
                0.5 * (qw * wq + qz * wp - qx * wr),
                0.5 * (qw * wr + qx * wq - qy * wp),
                tp + cxx * wq * wr,
                tq + cyy * wp * wr,
                tr + czz * wp * wq,
            )

        h = self.dt
        h2 = 0.5 * h
        k1 = deriv(vx, vy, vz, qw, qx, qy, qz, wp, wq, wr)
        k2 = deriv(
            vx + h2 * k1[3], vy + h2 * k1[4], vz + h2 * k1[5],
            qw + h2 * k1[6], qx + h2 * k1[7], qy + h2 * k1[8], qz + h2 * k1[9],
            wp + h2 * k1[10], wq + h2 * k1[11], wr + h2 * k1[12],
        )  # fmt: skip
        k3 = deriv(
            vx + h2 * k2[3], vy + h2 * k2[4], vz + h2 * k2[5],
            qw + h2 * k2[6], qx + h2 * k2[7], qy + h2 * k2[8], qz + h2 * k2[9],
            wp + h2 * k2[10], wq + h2 * k2[11], wr + h2 * k2[12],
        )  # fmt: skip
        k4 = deriv(
            vx + h * k3[3], vy + h * k3[4], vz + h * k3[5],
            qw + h * k3[6], qx + h * k3[7], qy + h * k3[8], qz + h * k3[9],
            wp + h * k3[10], wq + h * k3[11], wr + h * k3[12],
        )  # fmt: skip
        h6 = h / 6.0
        s = [px, py, pz, vx, vy, vz, qw, qx, qy, qz, wp, wq, wr]
        out = [s[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]) for i in range(13)]
        nw, nx, ny, nz = out[6], out[7], out[8], out[9]
        norm = math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        roll, pitch, yaw = quaternion_to_euler(nw / norm, nx / norm, ny / norm, nz / norm)
        return [*out[:6], roll, pitch, yaw, out[10], out[11], out[12]]
