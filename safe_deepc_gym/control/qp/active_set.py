"""Warm-started dual active-set method of Goldfarb and Idnani, in numpy, certified.

Goldfarb and Idnani's dual method (Math. Programming 27, 1983) solves a strictly convex QP
(``H`` positive definite) by starting from the unconstrained minimiser ``x0 = -H^-1 g`` and
adding violated constraints one at a time, keeping the iterate *dual feasible* throughout: with
the active rows ``A`` (linearly independent normals) and their multipliers ``lam_A >= 0``,

    x = x0 - H^-1 C_A^T lam_A

is the minimiser subject to ``C_A x = b_A``. Each iteration picks the most violated row ``p`` and
raises its multiplier; ``x`` moves along ``H^-1 n_p`` projected onto the active rows. A *full
step* makes ``p`` active; a *partial step* -- an active multiplier reaches zero first -- drops
that row and continues with ``p``, which is also how a ``p`` linearly dependent on the active
rows (a degenerate vertex, duplicated or parallel rows) is handled. The method stops when no row
is violated by more than ``tol``; no step length exists only if the QP is infeasible.

Here the box form ``l <= C x <= u`` is written as ``2 m`` one-sided rows ``C x <= u`` and
``-C x <= -l`` (index ``j >= m``: the lower bound of row ``j - m``), and everything works on the
precomputed ``K = C H^-1 C^T``: a step is one small Cholesky solve on ``K_AA`` and a few
matrix-vector products. Each solve starts from the previous active set (its largest independent,
dual-feasible part), which in a receding-horizon loop rarely changes between steps. Every answer
is certified and anything else goes to ProxQP (:mod:`~safe_deepc_gym.control.qp.certified`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray, IntArray
from safe_deepc_gym.control.qp.base import INF, QPError, QPSolution
from safe_deepc_gym.control.qp.certified import Certified, CertifiedDenseQP

__all__ = ["ActiveSetDenseQP"]

_DPOSV: Any = None


def _dposv() -> Any:
    """LAPACK ``dposv`` (Cholesky solve of a small SPD system), imported once."""
    global _DPOSV
    if _DPOSV is None:
        from scipy.linalg.lapack import dposv

        _DPOSV = dposv
    return _DPOSV


class ActiveSetDenseQP(CertifiedDenseQP):
    """Warm-started dual active-set solver for small dense strictly convex QPs, ProxQP fallback.

    Same interface as :class:`~safe_deepc_gym.control.qp.proxqp.PersistentDenseQP`
    (``update``/``solve``/``reset_warm_start``) plus :meth:`shift_warm_start`. Needs ``H``
    positive definite (checked by a Cholesky factorisation; otherwise every solve goes to
    ProxQP).

    Every returned solution is certified: the result is accepted only with multipliers of the
    right sign (``dual_tol``, relative), primal violation ``<= 10 tol`` and the stationarity
    residual ``||H x + g + C^T z||_inf <= stat_tol max(1, ||g||_inf)`` (1e-8), all computed on
    the returned ``x``; otherwise (infeasible data, iteration limit, numerical trouble) the same
    data go to a persistent ProxQP (``solver`` of the result ``"proxsuite"``, counted in
    ``n_fallbacks``).

    Parameters
    ----------
    H, C, l, u, g
        As for :class:`PersistentDenseQP` (box form).
    tol : float
        Primal tolerance (largest accepted constraint violation). Multiplier signs are
        checked to ``1e-11`` relative to the largest multiplier (attribute ``dual_tol``).
    max_iter : int, optional
        Rows added per solve before the fallback (default ``2 m + 10``).
    **proxsuite_options
        Passed to the fallback :class:`PersistentDenseQP`.
    """

    solver_name = "active_set"

    def __init__(self, H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                 g: ArrayLike | None = None, *, tol: float = 1e-7,
                 max_iter: int | None = None, **proxsuite_options: Any) -> None:
        t0 = time.perf_counter()
        super().__init__(H, C, l, u, g, **proxsuite_options)
        if not tol > 0:
            raise QPError(f"tol must be > 0, got {tol}")
        self.tol = float(tol)
        self.dual_tol = 1e-11
        self.stat_tol = 1e-8
        self._dep_tol = 1e-10  # relative Schur complement of a dependent row
        self.max_iter = int(2 * self.m + 10 if max_iter is None else max_iter)
        self._c_cache: dict[int, tuple[Any, FloatArray, FloatArray]] = {}
        self._factor_H()
        self._factor_C()
        self._active: list[int] = []  # doubled row indices (>= m: lower bounds)
        self._setup_time = time.perf_counter() - t0

    @property
    def active_set(self) -> tuple[int, ...]:
        """Doubled row indices the next solve starts from (``j >= m``: lower bound of ``j - m``)."""
        return tuple(self._active)

    # ------------------------------------------------------------- factors
    def _factor_H(self) -> None:
        import scipy.linalg

        try:
            cho = scipy.linalg.cho_factor(self.H, lower=True)
            d = np.abs(np.diag(cho[0]))
            # a nearly singular H (nearly linear cost) is left to ProxQP
            self._pd = bool(d.min() > 0 and (d.max() / d.min()) ** 2 < 1e10)
            self._Hinv = scipy.linalg.cho_solve(cho, np.eye(self.n)) if self._pd else None
        except np.linalg.LinAlgError:
            self._pd = False
            self._Hinv = None

    def _factor_C(self, key: ArrayLike | None = None) -> None:
        # doubled rows: j < m is "C_j x <= u_j", j >= m is "-C_j x <= -l_j"
        if not self._pd or self.m == 0:
            self._HiCt2 = np.zeros((self.n, 2 * self.m))
            self._K2 = np.zeros((2 * self.m, 2 * self.m))
            return
        # a caller that switches between a few constraint matrices (one per safe set) passes
        # the same array objects again: reuse their factorisations
        hit = self._c_cache.get(id(key)) if key is not None else None
        if hit is not None and hit[0] is key:
            self._HiCt2, self._K2 = hit[1], hit[2]
            return
        if self._Hinv is None:  # pragma: no cover - _pd implies a factorised H
            raise QPError("H is marked positive definite but has no inverse")
        C2 = np.vstack([self.C, -self.C])
        self._HiCt2 = self._Hinv @ C2.T
        K2 = C2 @ self._HiCt2
        self._K2 = 0.5 * (K2 + K2.T)
        if key is not None and len(self._c_cache) < 256:
            self._c_cache[id(key)] = (key, self._HiCt2, self._K2)

    # ---------------------------------------------------------- backend hooks
    def _backend_update(self, changed: dict[str, FloatArray]) -> None:
        """``H`` or ``C`` changes refactorise (a ``C`` seen before reuses its factors)."""
        if "H" in changed:
            self._c_cache.clear()
            self._factor_H()
            self._factor_C()
        if "C" in changed:
            self._factor_C(key=changed["C"])

    def _backend_reset(self) -> None:
        self._active = []

    def _backend_warm(self) -> bool:
        return bool(self._active)

    def _after_fallback(self, sol: QPSolution) -> None:
        self._active = []
        if sol.found and sol.z is not None:
            # warm-start the next active-set solve from ProxQP's active rows
            zz = sol.z
            self._active = [int(i) for i in np.flatnonzero(zz > 1e-9)] + [
                int(i) + self.m for i in np.flatnonzero(zz < -1e-9)]

    def shift_warm_start(self, row_map: ArrayLike, keep: ArrayLike | None = None) -> None:
        """Move the remembered active set for the next solve (receding-horizon shift).

        Parameters
        ----------
        row_map : array_like of int, shape (m,)
            New row index of each row (``-1``: forget it), e.g. the row of prediction step
            ``k - 1`` for the row of step ``k``.
        keep : array_like of int, optional
            Rows that stay active where they are in addition (e.g. terminal constraints).
        """
        rm = np.asarray(row_map, dtype=int).ravel()
        if rm.shape != (self.m,):
            raise QPError(f"row_map must have shape ({self.m},), got {rm.shape}")
        kp = set() if keep is None else {int(i) for i in np.asarray(keep).ravel()}
        new: list[int] = []
        for j in self._active:
            r, off = (j, 0) if j < self.m else (j - self.m, self.m)
            for cand in ((rm[r] + off) if rm[r] >= 0 else -1, j if r in kp else -1):
                if cand >= 0 and cand not in new:
                    new.append(int(cand))
        self._active = new

    # -------------------------------------------------------------- iteration
    def _dual_feasible_start(self, act: list[int], v0: FloatArray
                             ) -> tuple[list[int], FloatArray]:
        """Largest usable part of the warm-start set: independent rows, multipliers >= 0.

        Rows are taken in order while ``K_AA`` stays positive definite (linearly independent
        normals), then rows with negative multipliers are dropped until every multiplier of
        the equality-constrained solution on the set is >= 0: a dual-feasible start.
        """
        dposv = _dposv()
        K2 = self._K2
        while act:
            ia = np.array(act)
            _, lam, info = dposv(K2[ia][:, ia], v0[ia], lower=1)
            if info != 0:  # dependent rows: keep a greedily chosen independent subset
                keep: list[int] = []
                for j in act:
                    d = float(K2[j, j])
                    if keep:
                        ik = np.array(keep)
                        d -= float(K2[j, ik] @ np.linalg.solve(K2[ik][:, ik], K2[ik, j]))
                    if d > self._dep_tol * max(float(K2[j, j]), 1e-300):
                        keep.append(j)
                if len(keep) == len(act):
                    return [], np.zeros(0)
                act = keep
                continue
            if not np.all(np.isfinite(lam)):
                return [], np.zeros(0)
            if lam.min() >= 0.0:
                return act, lam
            act = [a for a, lv in zip(act, lam.tolist(), strict=True) if lv > 0.0]
        return [], np.zeros(0)

    def _backend_solve(self) -> Certified | None:
        """KKT point from the warm-started dual (Goldfarb-Idnani) iteration.

        Invariant: ``x = x0 - H^-1 C_A^T lam_A`` is the minimiser subject to the active rows
        ``A`` (linearly independent, ``lam_A >= 0``); see the module docstring. ``None``: not
        strictly convex, infeasible, or no convergence within ``max_iter`` (the caller falls
        back to ProxQP).
        """
        if not self._pd or self._Hinv is None:
            return None
        dposv = _dposv()
        tol = self.tol
        x0 = -(self._Hinv @ self.g)
        cx0 = self.C @ x0
        b2 = np.concatenate([self.u, -self.l])
        v0 = np.concatenate([cx0, -cx0])
        v0 -= b2  # violation of every doubled row at x0
        K2 = self._K2
        act = [j for j in self._active if b2[j] < INF / 2]  # drop rows whose bound vanished
        act, lam = self._dual_feasible_start(act, v0)
        dep_tol = self._dep_tol
        for _ in range(self.max_iter):
            if act:
                ia = np.array(act)
                v = v0 - K2[:, ia] @ lam
            else:
                ia = np.zeros(0, dtype=int)
                v = v0
            p = int(v.argmax())
            vp = float(v[p])
            if vp <= tol:
                x = x0 - self._HiCt2[:, ia] @ lam if act else x0
                return self._accept(x, ia, lam)
            lam_p = 0.0
            # raise lam_p until p is satisfied, dropping rows whose multiplier reaches 0
            for _inner in range(self.n + 1):
                kpp = float(K2[p, p])
                if act:
                    ia = np.array(act)
                    kap = K2[ia, p]
                    _, r, info = dposv(K2[ia][:, ia], kap, lower=1)
                    if info != 0 or not np.all(np.isfinite(r)):
                        return None
                    curv = kpp - float(kap @ r)
                else:
                    r = np.zeros(0)
                    curv = kpp
                t_full = vp / curv if curv > dep_tol * max(kpp, 1e-300) else np.inf
                t_part, k = np.inf, -1
                if act:
                    pos = np.flatnonzero(r > 1e-14 * max(1.0, float(np.abs(r).max())))
                    if pos.size:
                        ratios = lam[pos] / r[pos]
                        kk = int(ratios.argmin())
                        t_part, k = float(ratios[kk]), int(pos[kk])
                if t_full == np.inf and t_part == np.inf:
                    # p depends on the active rows with no room to move: the QP is infeasible,
                    # or p's violation is rounding at a degenerate vertex (the check decides)
                    x = x0 - self._HiCt2[:, ia] @ lam if act else x0
                    return self._accept(x, ia, lam)
                if t_full <= t_part:
                    lam = np.append(lam - t_full * r, lam_p + t_full) if act else \
                        np.array([lam_p + t_full])
                    act = act + [p]
                    break
                lam = lam - t_part * r
                lam_p += t_part
                vp -= t_part * curv
                lam = np.delete(lam, k)
                del act[k]
            else:
                return None
        return None

    def _accept(self, x: FloatArray, ia: IntArray, lam: FloatArray) -> Certified | None:
        """Certify the iterate: multiplier signs here, then the shared KKT check on ``x``."""
        m = self.m
        if ia.size and float(lam.min()) < -self.dual_tol * max(1.0, float(np.abs(lam).max())):
            return None
        lam2 = np.zeros(2 * m)
        if ia.size:
            lam2[ia] = np.maximum(lam, 0.0)
        z = lam2[:m] - lam2[m:]
        # stationarity checked explicitly: H^-1 is inexact when H is ill-conditioned
        ok = self._kkt_check(x, z, 10.0 * self.tol, self.stat_tol, gap=False)
        if ok is None:
            return None
        self._active = [int(j) for j in ia]
        return x, z, ok[0], ok[1], len(self._active)
