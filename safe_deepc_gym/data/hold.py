"""Model-free holds for closed-loop data collection (the pre-controllers of ``collect_data``).

A robot excited for ``T`` samples drifts; a lab operator keeps it near where the experiment
began. These controllers do that from the measured output alone. The recorded (applied)
inputs are the feedback plus the excitation, so the data stay persistently exciting; the DeePC
controller never sees the hold.

* :func:`hold_position` -- a proportional pull ``gain (anchor - p)`` for velocity-input robots.
* :class:`QuadAttitudeLoop` -- the PD velocity/attitude law of a quadcopter (rotor thrusts from
  a velocity command), gains from the airframe constants (mass, arm, inertia) only.
* :func:`quad_hold_position` -- a position hold on the rotor thrusts through that PD law.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .._typing import FloatArray

__all__ = ["QuadAttitudeLoop", "hold_position", "quad_hold_position"]


def hold_position(anchor: ArrayLike, output_indices: Sequence[int], gain: float = 1.0
                  ) -> Callable[[FloatArray], FloatArray]:
    """A model-free proportional pull back to ``anchor`` (closed-loop data collection).

    Parameters
    ----------
    anchor : array_like
        Position to hold (m).
    output_indices : sequence of int
        Which outputs are the position.
    gain : float
        Proportional gain (1/s).

    Returns
    -------
    callable
        ``y -> gain (anchor - y[output_indices])``.
    """
    idx = list(output_indices)
    a = np.asarray(anchor, dtype=np.float64)

    def controller(y: FloatArray) -> FloatArray:
        return gain * (a - np.asarray(y, dtype=np.float64)[idx])

    return controller


class QuadAttitudeLoop:
    """PD velocity/attitude law of a quadcopter: rotor thrusts (N) for a velocity command.

    The vertical channel is ``m (g + k_v (v_z,cmd - v_z))``; the horizontal channels tilt the
    thrust (roll/pitch commands ``k_v (v_cmd - v) / g``) and a PD with natural frequency
    ``w_att`` (damping 0.8) holds the attitude. Only the airframe constants enter.

    Parameters
    ----------
    params : object
        The airframe (``mass_kg``, ``gravity_m_s2``, ``arm_length_m``,
        ``yaw_torque_coefficient_m``, ``inertia_{xx,yy,zz}_kg_m2``), e.g.
        ``env.unwrapped.robot.params``.
    k_v : float
        Velocity gain (1/s).
    w_att : float
        Attitude natural frequency (rad/s).
    """

    def __init__(self, params: Any, k_v: float = 3.0, w_att: float = 15.0) -> None:
        p = params
        self._m, self._g = p.mass_kg, p.gravity_m_s2
        self._l, self._k = p.arm_length_m, p.yaw_torque_coefficient_m
        self._inertia = np.array([p.inertia_xx_kg_m2, p.inertia_yy_kg_m2, p.inertia_zz_kg_m2])
        self._kv, self._w = float(k_v), float(w_att)

    def thrust_at(self, y: ArrayLike, v_cmd: ArrayLike) -> FloatArray:
        """Rotor thrusts (N) for the velocity command ``v_cmd`` (m/s) at the 12-state ``y``."""
        y = np.asarray(y, dtype=np.float64)
        kv, w, z = self._kv, self._w, 0.8
        vel, att, rate = y[3:6], y[6:9], y[9:12]
        acc = kv * (np.asarray(v_cmd, dtype=np.float64) - vel)
        roll_c, pitch_c = -acc[1] / self._g, acc[0] / self._g
        ii = self._inertia
        tr = ii[0] * (w * w * (roll_c - att[0]) - 2 * z * w * rate[0])
        tp = ii[1] * (w * w * (pitch_c - att[1]) - 2 * z * w * rate[1])
        ty = ii[2] * (0.25 * w * w * (0.0 - att[2]) - z * w * rate[2])
        f = self._m * (self._g + acc[2])
        arm, k = self._l, self._k
        p_, r_, y_ = tp / (2 * arm), tr / (2 * arm), ty / (4 * k)
        return np.array([f / 4 - p_ + y_, f / 4 + r_ - y_, f / 4 + p_ + y_, f / 4 - r_ - y_])


def quad_hold_position(env: Any, anchor: ArrayLike, gain: float = 1.0,
                       v_max: float = 0.5) -> Callable[[FloatArray], FloatArray]:
    """Rotor-thrust pre-controller that keeps the quadcopter near ``anchor`` (data only).

    A proportional velocity command ``clip(gain (anchor - p), +-v_max)`` flown by
    :class:`QuadAttitudeLoop`.

    Parameters
    ----------
    env : gymnasium.Env
        A quadcopter env (``env.unwrapped.robot.params`` sets the PD gains).
    anchor : array_like (3,)
        Position to hold (m).
    gain : float
        Position gain (1/s), > 0.
    v_max : float
        Bound of the velocity command (m/s), > 0.

    Returns
    -------
    callable
        ``y (12,) -> thrusts (4,)``, in the env's action units (``action_from_thrust``).
    """
    if not (np.isfinite(gain) and gain > 0 and np.isfinite(v_max) and v_max > 0):
        raise ValueError(f"gain and v_max must be finite and > 0, got {gain}, {v_max}")
    loop = QuadAttitudeLoop(env.unwrapped.robot.params)
    to_action = getattr(env.unwrapped, "action_from_thrust", np.asarray)  # normalize_actions
    a = np.asarray(anchor, dtype=np.float64).ravel()
    if a.shape != (3,):
        raise ValueError(f"anchor must be a 3-D position, got shape {a.shape}")

    def controller(y: FloatArray) -> FloatArray:
        yy = np.asarray(y, dtype=np.float64)
        v = np.clip(gain * (a - yy[:3]), -v_max, v_max)
        return to_action(loop.thrust_at(yy, v))

    return controller
