"""Affine predictors: predicted inputs and outputs affine in ``(theta, omega)``.

Every predictor the controllers use (the exact reduced DeePC parametrisation of
:mod:`~safe_deepc_gym.control.deepc.model`, or a condensed state-space model) has the form

    u_f = Au_theta theta + Au_omega omega        (N n_u, time-major: u_{0|t}, ..., u_{N-1|t})
    y   = Ay_theta theta + Ay_omega omega        (N n_sel: y_{1|t}, ..., y_{N|t})
    reg = omega^T H_omega omega + 2 (H_theta theta)^T omega   (regularisation, 0 for models)

with ``theta`` what is measured (``[u_ini; y_ini]`` for DeePC, the state ``x_t`` for a model)
and ``omega`` the decision vector. :class:`AffinePredictor` is that map;
:class:`AffineDeePC` is the DeePC one with the extra data it carries (regularisation constant,
initial-trajectory residual, recovery maps of ``g`` and ``sigma``).

* :func:`predictor_from_deepc` checks that an :class:`AffineDeePC` exposes every output
  component (what a QP on the full output needs) and returns it as the predictor;
* :func:`predictor_from_state_space` condenses ``x+ = A x + B u``, ``y = C x`` with
  ``theta = x_t`` and ``omega = u_f``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data.iodata import DataError

__all__ = [
    "AffineDeePC",
    "AffinePredictor",
    "predictor_from_deepc",
    "predictor_from_state_space",
]


@dataclass(frozen=True)
class AffinePredictor:
    """``u_f``, ``y`` affine in ``(theta, omega)``; see the module docstring.

    Attributes
    ----------
    N, n_u, n_y : int
        Horizon and signal sizes.
    Au_theta, Au_omega, Ay_theta, Ay_omega : ndarray
        The affine maps.
    H_omega, H_theta : ndarray
        Regularisation (zeros for a model).
    kind : str
        "deepc" or "state_space".
    """

    N: int
    n_u: int
    n_y: int
    Au_theta: FloatArray
    Au_omega: FloatArray
    Ay_theta: FloatArray
    Ay_omega: FloatArray
    H_omega: FloatArray
    H_theta: FloatArray
    kind: str

    @property
    def n_omega(self) -> int:
        """Number of decision variables."""
        return int(self.Au_omega.shape[1])

    def predict(self, theta: FloatArray, omega: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Predicted ``u_f`` (N, n_u) and outputs (N, n_sel) for ``omega``."""
        u = self.Au_theta @ theta + self.Au_omega @ omega
        y = self.Ay_theta @ theta + self.Ay_omega @ omega
        return u.reshape(self.N, self.n_u), y.reshape(self.N, -1)


@dataclass(frozen=True)
class AffineDeePC(AffinePredictor):
    """Exact reduced DeePC parametrisation (see :mod:`safe_deepc_gym.control.deepc`).

    Attributes
    ----------
    T_ini, N, n_u, n_y : int
    output_components : tuple of int
        Output components present in ``y_sel`` (for every predicted step).
    robust : bool
        ROPT (slack ``sigma`` on ``y_ini``) or OPT (hard ``y_ini``).
    lambda_g, lambda_sigma : float
        Effective weights (``lambda_g`` after the optional column scaling).
    n_omega : int
        Number of decision variables ``omega``.
    Au_theta, Au_omega : ndarray
        ``u_f = Au_theta theta + Au_omega omega`` (physical units, time-major).
    Ay_theta, Ay_omega : ndarray
        ``y_sel = Ay_theta theta + Ay_omega omega``.
    H_omega, H_theta, C_theta : ndarray
        Regularisation ``omega^T H_omega omega + 2 (H_theta theta)^T omega + theta^T C_theta
        theta`` (equals ``lambda_g ||g||^2 + lambda_sigma ||sigma||^2``).
    ini_residual_map : ndarray
        ``E gamma - e`` at ``omega``-independent part (scaled units): nonzero for OPT when the
        initial trajectory is not consistent with the data (noise); zero otherwise.
    """

    T_ini: int
    output_components: tuple[int, ...]
    robust: bool
    lambda_g: float
    lambda_sigma: float
    C_theta: FloatArray
    ini_residual_map: FloatArray
    # recovery maps
    _gamma_theta: FloatArray
    _gamma_omega: FloatArray
    _xi_theta: FloatArray
    _xi_omega: FloatArray
    _Z: FloatArray
    _ZM: FloatArray
    _sigma_theta: FloatArray
    _sigma_zeta: FloatArray
    _V: FloatArray | None

    @property
    def n_theta(self) -> int:
        """Length of ``theta = [u_ini; y_ini]``."""
        return (self.n_u + self.n_y) * self.T_ini

    def theta(self, u_ini: ArrayLike, y_ini: ArrayLike) -> FloatArray:
        """Stack the initial trajectory into ``theta``.

        Parameters
        ----------
        u_ini : array_like, shape (T_ini, n_u) or (n_u T_ini,)
            Oldest first.
        y_ini : array_like, shape (T_ini, n_y) or (n_y T_ini,)
            Oldest first (with ``output_shift=1`` the last row is the current ``y_t``).

        Returns
        -------
        ndarray, shape (n_theta,)
        """
        u = np.asarray(u_ini, dtype=np.float64).ravel()
        y = np.asarray(y_ini, dtype=np.float64).ravel()
        if u.size != self.n_u * self.T_ini or y.size != self.n_y * self.T_ini:
            raise DataError(
                f"u_ini/y_ini must have {self.T_ini} samples of {self.n_u}/{self.n_y} entries, "
                f"got sizes {u.size} and {y.size}"
            )
        return np.concatenate([u, y])

    def regularization(self, theta: FloatArray, omega: FloatArray) -> float:
        """``lambda_g ||g||^2 + lambda_sigma ||sigma||^2`` at the optimal eliminated variables."""
        return float(
            omega @ self.H_omega @ omega
            + 2.0 * (self.H_theta @ theta) @ omega
            + theta @ self.C_theta @ theta
        )

    def recover(self, theta: FloatArray, omega: FloatArray) -> dict[str, FloatArray | None]:
        """Recover ``gamma``, ``g`` (if the data basis is stored) and ``sigma`` (ROPT).

        Returns
        -------
        dict
            ``gamma`` (r,), ``g`` (K,) or None, ``sigma`` (n_y T_ini,) (zeros for OPT).
        """
        xi = self._xi_theta @ theta + self._xi_omega @ omega
        zeta = self._gamma_omega @ omega + self._ZM @ xi
        gamma = self._gamma_theta @ theta + self._Z @ zeta
        sigma = self._sigma_theta @ theta + self._sigma_zeta @ zeta
        g = None if self._V is None else self._V @ gamma
        return {"gamma": gamma, "g": g, "sigma": sigma, "zeta": zeta}


def predictor_from_deepc(aff: AffineDeePC) -> AffinePredictor:
    """The DeePC parametrisation as a predictor of the full output.

    Raises
    ------
    ValueError
        If ``aff`` does not expose every output component.
    """
    comps = tuple(aff.output_components)
    if comps != tuple(range(aff.n_y)):
        raise ValueError(
            f"the DeePC parametrisation exposes outputs {comps}; build it with "
            f"output_components=range({aff.n_y})"
        )
    return aff


def predictor_from_state_space(
    A: ArrayLike,  # noqa: N803
    B: ArrayLike,  # noqa: N803
    C: ArrayLike,  # noqa: N803
    N: int,  # noqa: N803
) -> AffinePredictor:
    """Condense ``x+ = A x + B u``, ``y = C x`` over ``N`` steps (``theta = x_t``, ``omega = u``).

    ``y_{k|t} = C A^k x_t + sum_{j<k} C A^{k-1-j} B u_{j|t}`` for ``k = 1..N`` (strictly proper).
    """
    A_, B_, C_ = (np.atleast_2d(np.asarray(M, dtype=np.float64)) for M in (A, B, C))
    n, m = B_.shape
    p = C_.shape[0]
    N = int(N)
    if A_.shape != (n, n) or C_.shape[1] != n or N < 1:
        raise ValueError(
            f"need A (n, n), B (n, m), C (p, n) and N >= 1, got {A_.shape}, {B_.shape}, "
            f"{C_.shape}, N={N}"
        )
    Ay_theta = np.zeros((N * p, n))
    Ay_omega = np.zeros((N * p, N * m))
    Ak = np.eye(n)
    pows = [np.eye(n)]
    for _ in range(N):
        Ak = A_ @ Ak
        pows.append(Ak)
    for k in range(1, N + 1):
        Ay_theta[(k - 1) * p : k * p] = C_ @ pows[k]
        for j in range(k):
            Ay_omega[(k - 1) * p : k * p, j * m : (j + 1) * m] = C_ @ pows[k - 1 - j] @ B_
    return AffinePredictor(
        N=N, n_u=m, n_y=p,
        Au_theta=np.zeros((N * m, n)), Au_omega=np.eye(N * m),
        Ay_theta=Ay_theta, Ay_omega=Ay_omega,
        H_omega=np.zeros((N * m, N * m)), H_theta=np.zeros((N * m, n)), kind="state_space",
    )
