"""Quadratic weights of the predictive controllers (``||x||_W^2 = x^T W x``).

:func:`weight_matrix` reads a matrix or a diagonal (the baselines' QPs); :func:`psd_weight` also
takes a scalar (a multiple of the identity) or ``None`` (zero), checks positive semidefiniteness
and returns the symmetric part (the tracker's Remark 5.2 weights). :func:`plant_weight_in_actions`
expresses an input weight given in the plant's units (``R`` per N^2 on the quadcopter's rotor
thrusts) in the env's action units, through the slope (:func:`affine_slope`) of the env's map
from actions to plant inputs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray

__all__ = ["affine_slope", "plant_weight_in_actions", "psd_weight", "weight_matrix"]


def weight_matrix(W: ArrayLike, n: int, name: str) -> FloatArray:  # noqa: N803
    """A finite ``(n, n)`` matrix from a matrix or ``n`` diagonal weights.

    Raises
    ------
    ValueError
        If the shape or the values do not fit.
    """
    M = np.asarray(W, dtype=np.float64)
    M = np.diag(M) if M.ndim == 1 else M
    if M.shape != (n, n) or not np.all(np.isfinite(M)):
        raise ValueError(f"{name} must be a finite ({n}, {n}) matrix or {n} weights, got {M.shape}")
    return M


def psd_weight(W: ArrayLike | float | None, n: int, name: str,  # noqa: N803
               error: type[Exception] = ValueError) -> FloatArray:
    """A symmetric PSD ``(n, n)`` weight from ``None`` (zeros), a scalar, a diagonal or a matrix.

    Raises
    ------
    error
        If the result is not ``(n, n)`` or has a negative eigenvalue.
    """
    if W is None:
        return np.zeros((n, n))
    a = np.asarray(W, dtype=np.float64)
    if a.ndim == 0:
        a = float(a) * np.eye(n)
    elif a.ndim == 1:
        a = np.diag(a)
    if a.shape != (n, n) or np.any(np.linalg.eigvalsh(0.5 * (a + a.T)) < -1e-12):
        raise error(f"{name} must be a PSD ({n}, {n}) matrix, got {a.shape}")
    return 0.5 * (a + a.T)


def affine_slope(to_plant: Callable[[FloatArray], Any], n: int) -> FloatArray:
    """Per-input slope of the affine map ``to_plant`` from actions to plant inputs.

    Raises
    ------
    ValueError
        If the slope is not ``n`` finite positive numbers (not an increasing map per input).
    """
    scale = np.asarray(to_plant(np.ones(n)), dtype=np.float64) - np.asarray(
        to_plant(np.zeros(n)), dtype=np.float64)
    if scale.shape != (n,) or not np.all(np.isfinite(scale) & (scale > 0)):
        raise ValueError(
            f"the env's thrust_from_action must map actions affinely and increasingly onto the "
            f"plant's {n} inputs; its slope is {scale.tolist()}")
    return scale


def plant_weight_in_actions(weight: Any, scale: FloatArray | None) -> Any:
    """An input weight given per plant unit squared (``R`` per N^2), per action unit squared.

    With ``u_plant = scale * a + offset`` the term ``(u_plant - u_ref)' R (u_plant - u_ref)``
    is ``(a - a_ref)' D R D (a - a_ref)``, ``D = diag(scale)``: the same optimisation in the
    action units. A scalar stays a scalar when every input has the same scale; ``None``
    (either argument) and a unit scale return ``weight`` itself.
    """
    if scale is None or weight is None or np.all(scale == 1.0):
        return weight
    w = np.asarray(weight, dtype=np.float64)
    if w.ndim == 0:
        same = bool(np.all(scale == scale[0]))
        return float(w) * float(scale[0]) ** 2 if same else float(w) * scale**2
    if w.ndim == 1:
        return w * scale**2
    return scale[:, None] * w * scale[None, :]
