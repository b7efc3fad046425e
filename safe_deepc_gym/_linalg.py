"""Pseudo-inverse and null space of a constraint matrix, with one rank rule.

DeePC eliminates equality constraints ``E x = e`` by writing ``x = E^+ e + Z w`` with ``Z`` an
orthonormal basis of ``ker E``; the behavioural model (``control.deepc``) and the safety
filter's terminal-equilibrium QP both do so. Singular values at or below
``rtol * max(floor, s_max)`` count as zero, so that rows vanishing up to round-off are not
constraints.
"""

from __future__ import annotations

import numpy as np

from ._typing import FloatArray

__all__ = ["pinv_and_null"]


def pinv_and_null(E: FloatArray, rtol: float, floor: float = 0.0
                  ) -> tuple[FloatArray, FloatArray, int]:
    """``(E^+, Z, rank)`` of ``E`` (``m_e x r``) by one full SVD.

    Parameters
    ----------
    E : ndarray (m_e, r)
    rtol : float
        Relative rank threshold.
    floor : float
        Lower bound of the scale the threshold is relative to (``0``: the largest singular
        value alone).

    Returns
    -------
    pinv : ndarray (r, m_e)
    Z : ndarray (r, r - rank)
        Orthonormal null-space basis.
    rank : int
    """
    r = E.shape[1]
    if E.shape[0] == 0:
        return np.zeros((r, 0)), np.eye(r), 0
    U, s, Vt = np.linalg.svd(E, full_matrices=True)
    tol = rtol * max(floor, float(s[0]) if s.size else 0.0)
    rank = int(np.sum(s > tol))
    pinv = Vt[:rank].T @ (U[:, :rank].T / s[:rank, None])
    return pinv, Vt[rank:].T, rank
