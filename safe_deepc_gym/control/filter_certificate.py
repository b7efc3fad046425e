"""Closed-form certificate of a proposed input for the DeePC safety filter (no QP).

The filter's predictor (:mod:`safe_deepc_gym.control.filter_qp`) maps the initial trajectory
``theta = [u_ini; y_ini]`` and the free inputs ``v = [u_0; ...; u_{N-n_t-1}]`` (the last ``n_t``
inputs are the stop input) to the predicted outputs ``y = Py_theta theta + Yv v + y_c``. The
*braking candidate* of a proposal ``u_p`` keeps ``u_0 = u_p`` and picks the other free inputs
that keep the prediction closest to ``y_1``::

    min_{u_1..}  sum_{k=2..N} ||y_k - y_1||^2 + eps ||v_rest||^2      (eps = 1e-3)
    s.t.         y_{N-n_t} = ... = y_N                                  (terminal equilibrium)

Its minimiser is affine in ``z = [theta; u_p]``, so every constraint value of the candidate
(inputs in ``U``, outputs in the safe set ``F y_k <= h``) is an affine function ``M z + c - h``.
The proposal is certified in a set when ``max(M z + c - h) <= tol``: one matrix-vector product
per set, no QP. A certified candidate is a feasible point of the filter QP whose first input is
the proposal itself, so the QP would return ``u_p`` too.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from safe_deepc_gym._jit import jit
from safe_deepc_gym._linalg import pinv_and_null
from safe_deepc_gym._typing import FloatArray, IntArray

__all__ = ["BrakingCertificate", "PlanCheck", "fixed_or_none", "still_fixed", "stack_diff"]

#: Weight of the inputs in the braking candidate's least-squares objective.
BRAKING_INPUT_WEIGHT = 1e-3
#: The unit roundoff of float64.
_U = 2.0**-53


def fixed_or_none(h: FloatArray) -> FloatArray | None:
    """``h`` if it cannot change (read-only and owning its data: a switched set's), else None.

    What the filter derives from a set's offsets (their repetition over the outputs) is kept
    for such an ``h`` and recomputed for any other (:func:`still_fixed`).
    """
    return None if h.flags.writeable or h.base is not None else h


def still_fixed(h: FloatArray, kept: FloatArray | None) -> bool:
    """Whether ``h`` is ``kept`` (a :func:`fixed_or_none` of before) and still read-only."""
    return h is kept and not h.flags.writeable


def stack_diff(n_t: int, N: int, npos: int) -> FloatArray:  # noqa: N803
    """``D``: the differences ``y_{k+1} - y_k`` over the last ``n_t`` predicted outputs."""
    D = np.zeros((n_t * npos, N * npos))  # noqa: N806
    for j in range(n_t):
        k = N - n_t - 1 + j  # array index of y_{N-nt+j} (y_1 at index 0)
        D[j * npos:(j + 1) * npos, k * npos:(k + 1) * npos] = -np.eye(npos)
        D[j * npos:(j + 1) * npos, (k + 1) * npos:(k + 2) * npos] = np.eye(npos)
    return D


class BrakingCertificate:
    """Affine map ``z = [theta; u_p] -> constraint values`` of the braking candidate.

    Parameters
    ----------
    Py_th : ndarray, shape (N n_pos, n_theta)
        Predicted positions per unit of the initial trajectory.
    Yv : ndarray, shape (N n_pos, n_u (N - n_t))
        Predicted positions per unit of the free inputs.
    y_c : ndarray, shape (N n_pos,)
        Predicted positions of the ``n_t`` stop inputs.
    D : ndarray, shape (n_t n_pos, N n_pos)
        Terminal differences ``y_{k+1} - y_k`` over the last ``n_t`` steps.
    F_b : ndarray, shape (N m, N n_pos)
        Block-diagonal safe-set facets (``m`` facets per output).
    Fu_v : ndarray, shape (n_in, n_u (N - n_t))
        Block-diagonal input-set facets of the free inputs.
    fu : ndarray, shape (m_u,)
        Offsets of the input set ``U = {u : Fu u <= fu}``.
    stop_t : ndarray, shape (n_u n_t,)
        The stop input repeated ``n_t`` times.
    N, n_terminal, n_u, n_pos : int
        Horizon, number of final stop inputs, input dimension and number of position
        components.
    tol : float
        Absolute slack of the certificate (far below any safety margin).
    """

    def __init__(self, Py_th: FloatArray, Yv: FloatArray, y_c: FloatArray, D: FloatArray,
                 F_b: FloatArray, Fu_v: FloatArray, fu: FloatArray, stop_t: FloatArray, *,
                 N: int, n_terminal: int, n_u: int, n_pos: int, tol: float = 1e-9) -> None:  # noqa: N803
        nu, npos = n_u, n_pos
        n_th = Py_th.shape[1]
        nv = Yv.shape[1]
        Yv0, Yvr = Yv[:, :nu], Yv[:, nu:]
        # z-affine parts (z = [theta; u_p]): y = Yz z + Yvr v_rest + y_c
        Yz = np.hstack([Py_th, Yv0])
        Er = D @ Yvr
        Ez = -(D @ Yz)
        ec = -(D @ y_c)
        Erp, Zr, _ = pinv_and_null(Er, 1e-9, floor=max(float(np.abs(Yv).max()), 1e-300))
        Dl = np.zeros(((N - 1) * npos, N * npos))  # y_k - y_1, k = 2..N
        for k in range(1, N):
            Dl[(k - 1) * npos:k * npos, :npos] = -np.eye(npos)
            Dl[(k - 1) * npos:k * npos, k * npos:(k + 1) * npos] = np.eye(npos)
        eps = BRAKING_INPUT_WEIGHT
        # residual r = Qr v_rest + Qz z + qc and the penalty sqrt(eps) v_rest
        Qr = np.vstack([Dl @ Yvr, np.sqrt(eps) * np.eye(nv - nu)])
        Qz = np.vstack([Dl @ Yz, np.zeros((nv - nu, n_th + nu))])
        qc = np.concatenate([Dl @ y_c, np.zeros(nv - nu)])
        A = Qr @ Zr
        Bz = Qr @ Erp @ Ez + Qz
        bc = Qr @ Erp @ ec + qc
        Minv = np.linalg.solve(A.T @ A + 1e-12 * np.eye(A.shape[1]), A.T)
        Rz = Erp @ Ez - Zr @ (Minv @ Bz)
        rc = Erp @ ec - Zr @ (Minv @ bc)
        Vz = np.vstack([np.hstack([np.zeros((nu, n_th)), np.eye(nu)]), Rz])  # v = Vz z + vc
        vc = np.concatenate([np.zeros(nu), rc])
        Yfz = Yz + Yvr @ Rz
        yfc = y_c + Yvr @ rc
        self._M = np.vstack([Fu_v @ Vz, F_b @ Yfz])
        self._c = np.concatenate([Fu_v @ vc - np.tile(fu, N - n_terminal), F_b @ yfc])
        self._rows_out = slice(Fu_v.shape[0], Fu_v.shape[0] + F_b.shape[0])
        self._v = (Vz, vc)
        self._y = (Yfz, yfc)
        self._stop_t = stop_t
        self._z = np.zeros(n_th + nu)
        self._z_th, self._z_u = self._z[:n_th], self._z[n_th:]
        self.N, self.n_u, self.tol = N, nu, float(tol)
        # the last values()' array, and the offsets [0 (input rows); h per output] of a set
        # (check_values: one subtraction per set; kept for an h that cannot change)
        self._last: FloatArray | None = None
        self._r = np.zeros(self._M.shape[0])
        self._r_h = self._r[self._rows_out].reshape(N, -1)  # a view
        self._r_of: FloatArray | None = None
        #: the row most violated in the last failed check_values (None: the last one passed):
        #: ``(M_i, c_i, facet index in h or -1, margin factors)`` (:meth:`rejects`); per row the
        #: factor of ||z|| in its rounding margin
        self.hint: tuple[FloatArray, float, int, float, float] | None = None
        n = self._z.size
        gamma = n * _U / (1.0 - n * _U)  # any order of a dot's sums, FMA or not: gamma_n S
        norms = np.sqrt((self._M * self._M).sum(axis=1)) * (1.0 + 1e-9)  # >= ||M_i||
        self._margin_of = (norms * ((4.0 * gamma + 10.0 * _U * (1.0 + 3.0 * gamma))
                                    / math.sqrt(1.0 - gamma))).tolist()

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled: the offsets' view of ``_r`` again (numpy does not keep views), no cache."""
        self.__dict__.update(state)
        self._r_h, self._r_of = self._r[self._rows_out].reshape(self.N, -1), None
        self._z_th, self._z_u = self._z[:-self.n_u], self._z[-self.n_u:]

    def _load(self, theta: FloatArray, u_p: FloatArray) -> FloatArray:
        self._z_th[...] = theta  # z = [theta; u_p] in place (views)
        self._z_u[...] = u_p
        return self._z

    def check(self, theta: FloatArray, u_p: FloatArray, h: FloatArray) -> bool:
        """Whether the braking candidate starting with ``u_p`` satisfies every constraint.

        Parameters
        ----------
        theta : ndarray, shape (n_theta,)
            Initial trajectory ``[u_ini; y_ini]``.
        u_p : ndarray, shape (n_u,)
            Proposed first input (already in ``U``).
        h : ndarray, shape (m,)
            Offsets of the safe set ``{y_pos : F y_pos <= h}``.
        """
        return self.check_values(self.values(theta, u_p), h)

    def values(self, theta: FloatArray, u_p: FloatArray) -> FloatArray:
        """The candidate's constraint values without the set, ``M z + c`` (reused per set).

        Pass them to :meth:`check_values` for every set to test (one product per step).
        """
        base = self._M.dot(self._load(theta, u_p))
        base += self._c  # = M z + c (no second array)
        self._last = base
        return base

    def check_values(self, base: FloatArray, h: FloatArray) -> bool:
        """:meth:`check` from :meth:`values` (``base`` is not modified).

        ``max(M z + c - h) <= tol`` with ``h`` subtracted from every output row of its facet:
        for the last :meth:`values` (unchanged) as ``base - [0; h; ...; h]`` (the input rows
        minus 0.0 are themselves), the offsets kept for a read-only ``h`` owning its data (a
        switched set); a NaN fails (``argmax`` returns it).
        """
        tol = self.tol
        if base is self._last:
            if not still_fixed(h, self._r_of):
                self._r_h[:] = h  # over the N outputs
                self._r_of = fixed_or_none(h)
            v = base - self._r
        else:
            v = base.copy()
            vo = v[self._rows_out].reshape(self.N, -1)
            vo -= h
        i = v.argmax()  # v.item(i) = v.max() (no ufunc reduction; a NaN is returned)
        if v.item(i) <= tol:
            self.hint = None
            return True
        ro, c = self._rows_out, self._c.item(i)  # the row, c_i, its facet in h (-1: an input)
        k = int(i - ro.start) % h.size if ro.start <= i < ro.stop else -1
        self.hint = (self._M[i], c, k, self._margin_of[i], 10.0 * _U * abs(c))
        return False

    def rejects(self, theta: FloatArray, u_p: FloatArray, h: FloatArray) -> bool:
        """Whether :meth:`check` fails, shown by one row (False: not shown; then :meth:`check`).

        The row most violated in the last :meth:`check_values`, if that failed (else False: a
        certified proposal is seldom rejected the step after), is evaluated by one dot product
        ``d = M_i z`` (not the matrix product of :meth:`values`) and ``e = (d + c_i) - h_i``.
        ``|d - (M z)_i| <= 2 gamma_n S`` with ``S = sum_j |M_ij z_j| <= ||M_i|| ||z||`` (the
        computed ``z^T z`` is within ``gamma_n`` of its value, ``|d| <= (1 + gamma_n) S``), and the
        two additions round each value by at most ``u`` of its size: ``|e - v_i| <= 2 gamma_n S
        + 5 u (|d| + |c_i| + |h_i| + 2 gamma_n S)``. ``e`` beyond ``tol`` by twice this bound
        proves the row of :meth:`check` beyond ``tol``: the same verdict. A NaN or an overflow
        shows nothing.
        """
        if (hint := self.hint) is None:
            return False
        row, c, k, m_z, m_c = hint
        z = self._load(theta, u_p)
        r = h.item(k) if k >= 0 else 0.0
        e = (float(row.dot(z)) + c) - r
        return e > self.tol + m_z * math.sqrt(z.dot(z)) + m_c + 10.0 * _U * abs(r)  # NaN: False

    def plan(self, theta: FloatArray, u_p: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Inputs ``u_{0..N-1}`` (N, n_u) and positions ``y_{1..N}`` (N, n_pos) of the candidate."""
        z = self._load(theta, u_p)
        Vz, vc = self._v
        Yz, yc = self._y
        v = Vz @ z + vc
        u = np.concatenate([v, self._stop_t]).reshape(self.N, self.n_u)
        y = (Yz @ z + yc).reshape(self.N, -1)
        return u, y


class PlanCheck:
    """Every constraint of a plan ``w = [u_0; ...; u_{N-1}; y_1; ...; y_N]`` in one product.

    The rows ``Q w - r(h, s) <= tol`` are: inputs ``Fu u_k <= fu`` (``k < N - n_t``),
    positions ``F y_k <= h + s`` (every ``k``) and the terminal equilibrium
    ``|y_k - y_{N-n_t}| <= tol`` (``k > N - n_t``, as two one-sided rows).

    Parameters
    ----------
    Fu_v, fu_v : ndarray
        Block-diagonal input-set facets of the free inputs and their offsets.
    F : ndarray, shape (m, n_pos)
        Safe-set facets.
    N, n_terminal, n_u : int
        Horizon, number of final stop inputs, input dimension.
    """

    def __init__(self, Fu_v: FloatArray, fu_v: FloatArray, F: FloatArray, *, N: int,  # noqa: N803
                 n_terminal: int, n_u: int) -> None:
        m, npos = F.shape
        nU, k, nt = N * n_u, N - n_terminal, n_terminal  # noqa: N806
        n_in = Fu_v.shape[0]
        E = np.zeros((nt * npos, N * npos))  # noqa: N806 - y_{k+j} - y_k, j = 1..n_t
        for j in range(nt):
            E[j * npos:(j + 1) * npos, (k - 1) * npos:k * npos] = -np.eye(npos)
            E[j * npos:(j + 1) * npos, (k + j) * npos:(k + j + 1) * npos] = np.eye(npos)
        Q = np.zeros((n_in + N * m + 2 * E.shape[0], nU + N * npos))  # noqa: N806
        Q[:n_in, :Fu_v.shape[1]] = Fu_v
        Q[n_in:n_in + N * m, nU:] = np.kron(np.eye(N), F)
        Q[n_in + N * m:, nU:] = np.vstack([E, -E])
        nz = Q != 0.0  # Q in CSR (a row has a few nonzeros): _rows_within's arrays
        self._q_ptr = np.concatenate([[0], np.cumsum(nz.sum(axis=1))]).astype(np.intp)
        self._q_col = np.nonzero(nz)[1].astype(np.intp)
        self._q_val = Q[nz]
        self._r = np.zeros(Q.shape[0])
        self._r[:n_in] = fu_v
        self._h_rows, self._N = slice(n_in, n_in + N * m), N
        self._r_h = self._r[self._h_rows]  # h + s over the N outputs, a view
        self._h_rep = np.zeros(N * m)  # h over the N outputs (for the h of _r_of)
        self._r_of: tuple[FloatArray | None, float] = (None, 0.0)  # a read-only h and s
        # the compiled test loaded now (the first call of a process), not at a step
        _rows_within(self._q_ptr, self._q_col, self._q_val, np.zeros(Q.shape[1]), self._r, 0.0)

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled: the offsets' view of ``_r`` again (numpy does not keep views), no cache."""
        self.__dict__.update(state)
        self._r_h, self._r_of = self._r[self._h_rows], (None, 0.0)

    def ok(self, w: FloatArray, h: FloatArray, s: float, tol: float) -> bool:
        """Whether the plan ``w`` meets every row to within ``tol`` in ``F y <= h + s``."""
        h0, s0 = self._r_of
        same = still_fixed(h, h0)
        if not same or s != s0:  # the active set's rows stay
            if not same:  # the same h: its repetition stays
                self._h_rep = np.tile(h, self._N)
            if s != 0.0:
                np.add(self._h_rep, s, out=self._r_h)  # = (h + s) per output
            else:
                self._r_h[:] = self._h_rep
            self._r_of = (fixed_or_none(h), s)
        return bool(_rows_within(self._q_ptr, self._q_col, self._q_val, w, self._r, tol))


@jit
def _rows_within(ptr: IntArray, col: IntArray, val: FloatArray, w: FloatArray, r: FloatArray,
                 tol: float) -> bool:
    """Whether ``w`` is finite and every row of ``Q w - r`` is ``<= tol`` (``Q`` in CSR).

    A finite ``w`` makes each skipped product ``0 w_j`` a zero, so a row's sum is the dense
    product's up to the order of its nonzero terms (the same float for up to two, and the
    verdict the same unless the row lies within rounding of ``tol``). NaN: False.
    """
    for j in range(w.shape[0]):
        if not abs(w[j]) < np.inf:
            return False
    for i in range(r.shape[0]):
        acc = 0.0
        for p in range(ptr[i], ptr[i + 1]):
            acc += val[p] * w[col[p]]
        if not acc - r[i] <= tol:
            return False
    return True
