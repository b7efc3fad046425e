"""Subspace identification (PO-MOESP / N4SID family) of a discrete-time LTI state-space model.

The Sec. 6.2 baseline "subspace identification DeePC" identifies a state-space model
``x+ = A x + B u``, ``y = C x + D u`` from the same input-output data that Algorithm 4 uses and
predicts with it instead of the behavioural model (9). The identification is the standard
past-output MOESP algorithm (Verhaegen 1994; Van Overschee & De Moor 1996, ch. 4):

1. block Hankel matrices of past/future inputs and outputs with ``i`` block rows each
   (the mosaic Hankel matrices of Sec. 5.1 over the experiments, depth ``2 i``: no column
   straddles two experiments);
2. the LQ factorisation of ``[U_f; U_p; Y_p; Y_f]`` (a QR of the transpose); the block
   ``L_{42}`` is the projection of the future outputs onto the past data orthogonally to the
   future inputs (the oblique projection up to a full-rank right factor);
3. its SVD: the order ``n`` is the number of singular values above ``rtol * s_1`` (or given);
   the extended observability matrix is ``Gamma_i = U_1 S_1^{1/2}``;
4. ``C`` = first block row of ``Gamma_i``; ``A`` from the shift invariance
   ``Gamma_i[:-l] A = Gamma_i[l:]`` (least squares);
5. ``B``, ``D`` (and one initial state per experiment) by linear least squares on the output
   equation ``y_t = C A^t x_0 + sum_k C A^{t-k-1} B u_k + D u_t``.

On exact (noise-free) data of a system of order ``n`` with persistently exciting inputs the
identified model equals the true one up to a similarity transform: Markov parameters and
eigenvalues are recovered to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data.hankel import mosaic_hankel

__all__ = ["IdentificationError", "StateSpaceModel", "n4sid"]


class IdentificationError(ValueError):
    """Raised for data or options that do not allow a subspace identification."""


@dataclass(frozen=True)
class StateSpaceModel:
    """A discrete-time LTI model ``x+ = A x + B u``, ``y = C x + D u``.

    Attributes
    ----------
    A, B, C, D : ndarray
        Shapes (n, n), (n, m), (l, n), (l, m).
    dt : float
        Sampling period (``nan`` if unknown).
    singular_values : ndarray
        Singular values of the projected Hankel matrix (for order selection diagnostics).
    info : dict
        Identification details (block rows, order rule, fit residual).
    """

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    dt: float = float("nan")
    singular_values: FloatArray = field(default_factory=lambda: np.zeros(0))
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        A, B, C, D = (np.array(M, dtype=np.float64, ndmin=2) for M in (self.A, self.B, self.C,
                                                                        self.D))
        n = A.shape[0]
        if A.shape != (n, n) or B.shape[0] != n or C.shape[1] != n or D.shape != (
            C.shape[0],
            B.shape[1],
        ):
            raise IdentificationError(
                f"inconsistent shapes A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape}: need "
                "(n, n), (n, m), (l, n), (l, m)"
            )
        for name, M in zip("ABCD", (A, B, C, D), strict=True):
            M.setflags(write=False)
            object.__setattr__(self, name, M)

    @property
    def n_x(self) -> int:
        """State dimension ``n``."""
        return int(self.A.shape[0])

    @property
    def n_u(self) -> int:
        """Input dimension ``m``."""
        return int(self.B.shape[1])

    @property
    def n_y(self) -> int:
        """Output dimension ``l``."""
        return int(self.C.shape[0])

    def eigenvalues(self) -> NDArray[np.complex128]:
        """Eigenvalues of ``A`` (invariant under similarity), as complex numbers."""
        return np.asarray(np.linalg.eigvals(self.A), dtype=np.complex128)

    def markov_parameters(self, k: int) -> FloatArray:
        """The first ``k`` Markov parameters ``D, CB, CAB, ...`` stacked, shape (k, l, m)."""
        if int(k) < 1:
            raise IdentificationError(f"k must be >= 1, got {k}")
        out = [self.D]
        Ak_B = self.B
        for _ in range(int(k) - 1):
            out.append(self.C @ Ak_B)
            Ak_B = self.A @ Ak_B
        return np.stack(out)

    def observability(self, N: int) -> FloatArray:  # noqa: N803
        """Extended observability matrix ``[C; CA; ...; CA^{N-1}]``, shape (N l, n)."""
        rows = []
        M = self.C
        for _ in range(int(N)):
            rows.append(M)
            M = M @ self.A
        return np.vstack(rows)

    def toeplitz(self, N: int) -> FloatArray:  # noqa: N803
        """Block lower-triangular Toeplitz matrix of the Markov parameters, shape (N l, N m)."""
        N = int(N)
        mp = self.markov_parameters(N)
        l, m = self.n_y, self.n_u  # noqa: E741
        T = np.zeros((N * l, N * m))
        for r in range(N):
            for c in range(r + 1):
                T[r * l : (r + 1) * l, c * m : (c + 1) * m] = mp[r - c]
        return T

    def simulate(self, u: ArrayLike, x0: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
        """Simulate from ``x0`` (zeros by default); returns ``(y (T, l), x (T + 1, n))``."""
        U = np.array(u, dtype=np.float64, ndmin=2)
        if U.shape[1] != self.n_u:
            raise IdentificationError(f"u must have shape (T, {self.n_u}), got {U.shape}")
        x = np.zeros(self.n_x) if x0 is None else np.asarray(x0, dtype=np.float64).ravel()
        xs = [x]
        ys = []
        for ut in U:
            ys.append(self.C @ x + self.D @ ut)
            x = self.A @ x + self.B @ ut
            xs.append(x)
        return np.array(ys).reshape(len(U), self.n_y), np.array(xs)

    def estimate_current_state(self, u_past: ArrayLike, y_past: ArrayLike) -> FloatArray:
        """Least-squares estimate of the state at the *last* output of a window.

        Parameters
        ----------
        u_past : array_like, shape (p - 1, m)
            The inputs between the outputs (oldest first).
        y_past : array_like, shape (p, l)
            The last ``p`` outputs, the current one last.

        Returns
        -------
        ndarray, shape (n,)
            ``x_t`` with ``y_t = C x_t (+ D u_t)``; exact for noise-free data and ``D = 0``
            (for ``D != 0`` the unknown current input's feedthrough is ignored).
        """
        Y = np.array(y_past, dtype=np.float64, ndmin=2)
        p = Y.shape[0]
        U = np.array(u_past, dtype=np.float64).reshape(-1, self.n_u) if p > 1 else np.zeros(
            (0, self.n_u)
        )
        if U.shape[0] != p - 1 or Y.shape[1] != self.n_y:
            raise IdentificationError(
                f"need u_past (p - 1, {self.n_u}) and y_past (p, {self.n_y}), got {U.shape} and "
                f"{Y.shape}"
            )
        return self._state_after(U, Y, self.toeplitz(p)[:, : (p - 1) * self.n_u])

    def estimate_state(self, u_past: ArrayLike, y_past: ArrayLike) -> FloatArray:
        """Least-squares estimate of the *current* state from a window of past data.

        Parameters
        ----------
        u_past, y_past : array_like, shapes (p, m) and (p, l)
            The last ``p`` inputs and outputs (oldest first), ``p`` at least the observability
            index of ``(A, C)``.

        Returns
        -------
        ndarray, shape (n,)
            ``x_t`` after the window, exact for noise-free data of the model.
        """
        U = np.array(u_past, dtype=np.float64, ndmin=2)
        Y = np.array(y_past, dtype=np.float64, ndmin=2)
        p = U.shape[0]
        if Y.shape != (p, self.n_y) or U.shape[1] != self.n_u:
            raise IdentificationError(
                f"u_past {U.shape} and y_past {Y.shape} must be (p, {self.n_u}) and "
                f"(p, {self.n_y})"
            )
        return self._state_after(U, Y, self.toeplitz(p))

    def _state_after(self, U: FloatArray, Y: FloatArray, G: FloatArray) -> FloatArray:  # noqa: N803
        """Fit ``x_0`` to ``Y = O x_0 + G U`` (least squares), then propagate it through ``U``."""
        O = self.observability(Y.shape[0])  # noqa: E741
        x, *_ = np.linalg.lstsq(O, Y.ravel() - G @ U.ravel(), rcond=None)
        for ut in U:
            x = self.A @ x + self.B @ ut
        return np.asarray(x, dtype=np.float64)


def _segments(
    data: Any, y: ArrayLike | None
) -> tuple[list[tuple[FloatArray, FloatArray]], float]:
    if y is None:
        if not hasattr(data, "segments"):
            raise IdentificationError(
                f"pass an IOData (with .segments()) or arrays u, y; got {type(data).__name__}"
            )
        segs = [(np.asarray(u, float), np.asarray(yy, float)) for u, yy in data.segments()]
        return segs, float(getattr(data, "dt", float("nan")))
    U = np.array(data, dtype=np.float64)
    Y = np.array(y, dtype=np.float64)
    U = U[:, None] if U.ndim == 1 else U
    Y = Y[:, None] if Y.ndim == 1 else Y
    if U.ndim != 2 or Y.ndim != 2 or U.shape[0] != Y.shape[0]:
        raise IdentificationError(
            f"u and y must be (T, m) and (T, l) with equal T, got {U.shape} and {Y.shape}"
        )
    return [(U, Y)], float("nan")


def n4sid(
    data: Any,
    y: ArrayLike | None = None,
    *,
    order: int | None = None,
    block_rows: int | None = None,
    rtol: float = 1e-6,
    max_order: int | None = None,
    feedthrough: bool = True,
) -> StateSpaceModel:
    """Identify ``(A, B, C, D)`` from input-output data by PO-MOESP.

    Parameters
    ----------
    data : IOData or array_like
        An :class:`~safe_deepc_gym.data.IOData` (all experiments are used), or the inputs
        ``u`` (T, m) when ``y`` is given.
    y : array_like, optional
        Outputs (T, l) aligned with ``u`` (``y_t = C x_t + D u_t``).
    order : int, optional
        Model order ``n``; by default the number of singular values above ``rtol * s_1``
        (capped by ``max_order``).
    block_rows : int, optional
        Past/future horizon ``i`` (``i * l`` must exceed the order); default 10, lowered to
        ``(T - 1) // 2`` for short data.
    rtol : float
        Relative singular-value threshold of the automatic order selection.
    max_order : int, optional
        Upper bound of the automatic order (default ``i * l - 1``).
    feedthrough : bool
        Estimate ``D`` (True) or fix ``D = 0`` (strictly proper robots).

    Returns
    -------
    StateSpaceModel

    Raises
    ------
    IdentificationError
        If the data is too short for ``block_rows``, or ``order`` is out of range.
    """
    segs, dt = _segments(data, y)
    m = segs[0][0].shape[1]
    l = segs[0][1].shape[1]  # noqa: E741
    longest = max(u.shape[0] for u, _ in segs)
    i = int(block_rows) if block_rows is not None else max(1, min(10, (longest - 1) // 2))
    if i < 1:
        raise IdentificationError(f"block_rows must be >= 1, got {block_rows}")
    if longest < 2 * i + 1:
        raise IdentificationError(
            f"the longest experiment has {longest} samples; block_rows={i} needs at least "
            f"{2 * i + 1}: collect longer data or lower block_rows"
        )
    # 1. mosaic block Hankel matrices of depth 2 i (experiments shorter than 2 i are skipped)
    Hu = mosaic_hankel([u for u, _ in segs], 2 * i)
    Hy = mosaic_hankel([yy for _, yy in segs], 2 * i)
    n_cols = Hu.shape[1]
    Up, Uf = Hu[: i * m], Hu[i * m :]
    Yp, Yf = Hy[: i * l], Hy[i * l :]
    Wp = np.vstack([Up, Yp])
    # 2. LQ factorisation of [Uf; Wp; Yf]
    M = np.vstack([Uf, Wp, Yf]) / np.sqrt(n_cols)
    # numpy's stub types every mode as QRResult; mode="r" returns the array R alone
    R = cast(FloatArray, np.linalg.qr(M.T, mode="r"))
    L = R.T
    a, b = i * m, i * m + Wp.shape[0]
    L42 = L[b:, a:b]
    # 3. SVD and order
    Us, s, _ = np.linalg.svd(L42, full_matrices=False)
    cap = i * l - 1 if max_order is None else min(int(max_order), i * l - 1)
    if order is None:
        s1 = s[0] if s.size and s[0] > 0 else 1.0
        n = int(np.sum(s > rtol * s1))
        n = max(1, min(n, cap))
    else:
        n = int(order)
        if not 1 <= n <= cap:
            raise IdentificationError(
                f"order={order} is out of range [1, {cap}] for block_rows={i} and {l} outputs: "
                "raise block_rows or lower the order"
            )
    Gam = Us[:, :n] * np.sqrt(s[:n])
    # 4. C and A
    C = Gam[:l]
    A, *_ = np.linalg.lstsq(Gam[:-l], Gam[l:], rcond=None)
    # 5. B, D and initial states by least squares on the output equation
    n_exp = len(segs)
    cols_B = n * m
    cols_D = l * m if feedthrough else 0
    rows_all, rhs_all = [], []
    for e, (u, yy) in enumerate(segs):
        T = u.shape[0]
        # free response C A^t for t = 0..T-1
        CA = np.empty((T, l, n))
        Mt = C.copy()
        for t in range(T):
            CA[t] = Mt
            Mt = Mt @ A
        Phi = np.zeros((T * l, n * n_exp + cols_B + cols_D))
        Phi[:, e * n : (e + 1) * n] = CA.reshape(T * l, n)
        # y_t contribution of B: C dx_t/dvec(B), dx_t = A dx_{t-1} + kron(u_{t-1}^T, I_n)
        off = n * n_exp
        dx = np.zeros((n, cols_B))
        eye_n = np.eye(n)
        for t in range(1, T):
            dx = A @ dx + np.kron(u[t - 1][None, :], eye_n)
            Phi[t * l : (t + 1) * l, off : off + cols_B] = C @ dx
        if feedthrough:
            for t in range(T):
                Phi[t * l : (t + 1) * l, off + cols_B :] = np.kron(u[t][None, :], np.eye(l))
        rows_all.append(Phi)
        rhs_all.append(yy.ravel())
    Phi = np.vstack(rows_all)
    rhs = np.concatenate(rhs_all)
    theta, *_ = np.linalg.lstsq(Phi, rhs, rcond=None)
    off = n * n_exp
    B = theta[off : off + cols_B].reshape((n, m), order="F")
    D = (
        theta[off + cols_B :].reshape((l, m), order="F")
        if feedthrough
        else np.zeros((l, m))
    )
    resid = float(np.linalg.norm(Phi @ theta - rhs) / max(np.linalg.norm(rhs), 1e-300))
    rule = "given" if order is not None else f"s > {rtol:g} s_1"
    return StateSpaceModel(A, B, C, D, dt=dt, singular_values=s, info={
        "block_rows": i, "order": n, "order_rule": rule, "relative_residual": resid,
        "n_columns": n_cols,
    })
