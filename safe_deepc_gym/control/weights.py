"""Quadratic weights of the predictive controllers (``||x||_W^2 = x^T W x``).

:func:`weight_matrix` reads a matrix or a diagonal (the baselines' QPs); :func:`psd_weight` also
takes a scalar (a multiple of the identity) or ``None`` (zero), checks positive semidefiniteness
and returns the symmetric part (the tracker's Remark 5.2 weights).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray

__all__ = ["psd_weight", "weight_matrix"]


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
