"""The dense box-form QP every solver of :mod:`safe_deepc_gym.control.qp` solves, and its result.

Every solver object solves

    minimize    1/2 x^T H x + g^T x
    subject to  l <= C x <= u,

with ``H`` (n x n) symmetric positive semidefinite and ``C`` (m x n). This is ProxQP's native
form: an equality row has ``l_i = u_i``, a one-sided row ``l_i = -INF`` or ``u_i = +INF``, and a
padding row is a zero row with ``l = -INF, u = +INF``. The structure (``n``, ``m``) is fixed when
the object is built; only the values change.

The interface shared by all backends (:class:`_DenseQP`):

* ``update(g=..., l=..., u=..., H=..., C=...)`` records new values (shapes checked, bounds
  clipped to ``+-INF``, ``H`` symmetrised, ``C`` checked unless it is one of the matrices
  checked once by ``prevalidate_C``) and hands the changed items to the backend's
  ``_apply_update`` hook (a step's ``g`` and ``u`` alone: ``_apply_gu``, no dict); the time
  spent is reported as the next solve's ``setup_time``. ``update_vectors(g, u)``: the same for
  a caller's own float64 vectors of the right shapes (not checked again).
* ``solve()`` returns a :class:`QPSolution` and never raises for a solver failure.
* ``reset_warm_start()`` makes the next solve cold.

The optimality conditions (KKT) of ``(x, z)``, with ``z_i > 0`` for an active upper bound and
``z_i < 0`` for an active lower bound, are

    primal:          l <= C x <= u,
    stationarity:    H x + g + C^T z = 0,
    complementarity: z_i^+ (u - C x)_i = 0 and z_i^- (C x - l)_i = 0;

:func:`primal_residual` and the certified solvers' KKT check
(:meth:`~safe_deepc_gym.control.qp.certified.CertifiedDenseQP._kkt_check`) evaluate them from the
data alone, independently of any solver.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._jit import plain
from safe_deepc_gym._typing import FloatArray

__all__ = ["INF", "QPError", "QPSolution", "check_data", "primal_residual"]

#: Value used for absent bounds (ProxQP accepts it as infinite).
INF = 1e20


class QPError(ValueError):
    """Invalid QP data (shapes, non-finite matrices) or an unknown solver."""


@dataclass
class QPSolution:
    """Result of one QP solve (qpsolvers-like).

    Attributes
    ----------
    x : ndarray or None
        Primal solution (``None`` if the solver returned nothing usable).
    z : ndarray or None
        Multipliers of ``l <= C x <= u`` (positive: upper bound active).
    status : str
        ``"solved"``, ``"max_iter"``, ``"primal_infeasible"``, ``"dual_infeasible"``,
        ``"closest_primal_feasible"``, ``"time_limit"`` (a time budget ran out), ``"nan"``,
        ``"error"`` or ``"not_run"``.
    found : bool
        ``status == "solved"`` and ``x`` finite.
    objective : float
        ``1/2 x^T H x + g^T x`` (``nan`` if no ``x``, or from a certified solver whose
        ``compute_objective`` is False).
    primal_residual : float
        ``max(0, max(C x - u), max(l - C x))`` computed independently of the solver.
    dual_residual : float
        As reported by the solver (``nan`` if unknown).
    iterations : int
    setup_time : float
        Seconds spent in data updates since the previous solve (``update``/``init``).
    solve_time : float
        Wall-clock seconds of the solve call.
    solver : str
    warm_started : bool
    extras : dict
    kkt_certified : bool
        ``(x, z)`` passed the KKT check of a certified solver
        (:class:`~safe_deepc_gym.control.qp.certified.CertifiedDenseQP`): ``x`` is then finite
        (a NaN or inf entry makes the stationarity residual non-finite).
    """

    x: FloatArray | None
    z: FloatArray | None = None
    status: str = "not_run"
    found: bool = False
    objective: float = float("nan")
    primal_residual: float = float("inf")
    dual_residual: float = float("nan")
    iterations: int = 0
    setup_time: float = 0.0
    solve_time: float = 0.0
    solver: str = ""
    warm_started: bool = False
    extras: dict[str, Any] = field(default_factory=dict)
    kkt_certified: bool = False

    def is_optimal(self, primal_tol: float = 1e-5) -> bool:
        """``found`` and primal residual below ``primal_tol``."""
        return bool(self.found and self.primal_residual <= primal_tol)


def _vec(name: str, v: ArrayLike | None, n: int, default: float) -> FloatArray:
    if v is None:
        return np.full(n, default)
    a = np.asarray(v, dtype=np.float64).ravel()
    if a.shape != (n,):
        raise QPError(f"{name} must have shape ({n},), got {a.shape}")
    if np.any(np.isnan(a)):
        raise QPError(f"{name} has NaN entries at {np.flatnonzero(np.isnan(a))[:5].tolist()}")
    return plain(a)


def _mat(name: str, M: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    a = np.asarray(M, dtype=np.float64)
    if a.shape != shape:
        raise QPError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise QPError(f"{name} has non-finite entries; replace them by numbers")
    return plain(a)  # writable and C-ordered: DAQP refuses a read-only buffer


def _check_budget(budget: float | None) -> float | None:
    """A validated per-solve time budget (s): ``None`` or a positive finite number."""
    if budget is None:
        return None
    b = float(budget)
    if not (np.isfinite(b) and b > 0):
        raise QPError(f"the time budget must be a positive number of seconds or None, got "
                      f"{budget!r}")
    return b




def _as_vec(v: ArrayLike, n: int) -> FloatArray:
    """``v`` as a float64 array of shape (n,): as it is if writable and C-ordered, else a copy.

    DAQP's binding refuses a read-only buffer, and the compiled KKT check would specialise on
    one (:func:`safe_deepc_gym._jit.plain`).
    """
    a = plain(v)
    return a if a.shape == (n,) else a.reshape(n)


#: ``-INF``, ``INF`` and 0 as 0-d arrays: a ufunc takes them faster than Python floats
_NEG_INF_0D, _INF_0D, ZERO_0D = np.array(-INF), np.array(INF), np.zeros(())


#: the clip ufunc itself (np.clip's Python wrapper costs more than the clip; numpy 1.x: core)
_clip_ufunc: Any = (getattr(np, "_core", None) or np.core).umath.clip


def _clip_inf(a: FloatArray) -> FloatArray:
    """``np.clip(a, -INF, INF)`` (a new array; NaN stays NaN) in one ufunc call.

    The ufunc's ``min(max(a, -INF), INF)`` with NaN kept: the values of ``np.maximum`` then
    ``np.minimum``.
    """
    return _clip_ufunc(a, _NEG_INF_0D, _INF_0D)  # type: ignore[no-any-return]


def primal_residual(C: FloatArray, l: FloatArray, u: FloatArray, x: FloatArray) -> float:  # noqa: E741
    """Largest violation of ``l <= C x <= u`` (0 when feasible)."""
    if C.shape[0] == 0:
        return 0.0
    cx = C @ x
    return float(max(0.0, np.max(cx - u), np.max(l - cx)))


def check_data(
    H: ArrayLike,  # noqa: N803
    C: ArrayLike,  # noqa: N803
    l: ArrayLike | None,  # noqa: E741
    u: ArrayLike | None,
    g: ArrayLike | None,
) -> tuple[int, int, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
    """Validated box-form QP data ``(n, m, H, C, l, u, g)``.

    ``H`` is symmetrised, bounds are clipped to ``+-INF`` (absent: ``-INF`` / ``INF``), ``g``
    defaults to zeros. Raises :class:`QPError` for wrong shapes or non-finite matrices.
    """
    Hm = np.asarray(H, dtype=np.float64)
    if Hm.ndim != 2 or Hm.shape[0] != Hm.shape[1]:
        raise QPError(f"H must be square, got {Hm.shape}")
    n = Hm.shape[0]
    Cm = np.asarray(C, dtype=np.float64).reshape(-1, n)
    m = Cm.shape[0]
    return (n, m, _mat("H", 0.5 * (Hm + Hm.T), (n, n)), _mat("C", Cm, (m, n)),
            np.clip(_vec("l", l, m, -INF), -INF, INF), np.clip(_vec("u", u, m, INF), -INF, INF),
            _vec("g", g, n, 0.0))


class _DenseQP:
    """Validated QP data and :meth:`update`, shared by every solver object.

    Parameters
    ----------
    H, C, l, u, g
        Box-form data (:func:`check_data`; ``l``/``u`` ``None``: absent, ``g`` ``None``: 0).

    Notes
    -----
    Subclasses call ``super().__init__(H, C, l, u, g)`` and implement ``solve``,
    ``reset_warm_start`` and ``_apply_update(changed)``, which receives the validated changed
    items (keys among ``"g", "l", "u", "H", "C"``; the values are the new attributes), and
    may override ``_apply_gu(g, u)`` (an update of ``g`` and ``u`` only; default: through
    ``_apply_update``).
    """

    solver_name: str
    n: int
    m: int
    H: FloatArray
    C: FloatArray
    l: FloatArray  # noqa: E741
    u: FloatArray
    g: FloatArray
    _setup_time: float = 0.0
    #: :meth:`prevalidate_C`'s matrices by ``id`` (``None``: every ``C`` is checked)
    _known_C: dict[int, FloatArray] | None = None  # noqa: N815
    #: ``l`` has a NaN entry (possible through :meth:`update` only; ``check_data`` rejects one)
    _l_has_nan: bool = False

    def __init__(
        self,
        H: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        l: ArrayLike | None,  # noqa: E741
        u: ArrayLike | None,
        g: ArrayLike | None,
    ) -> None:
        self.n, self.m, self.H, self.C, self.l, self.u, self.g = check_data(H, C, l, u, g)

    def update(
        self,
        *,
        g: ArrayLike | None = None,
        l: ArrayLike | None = None,  # noqa: E741
        u: ArrayLike | None = None,
        H: ArrayLike | None = None,  # noqa: N803
        C: ArrayLike | None = None,  # noqa: N803
    ) -> None:
        """Record new QP data (same shapes; bounds clipped to +-INF, ``H`` symmetrised).

        Applied at the next ``solve``; the time spent here is part of that solve's
        ``setup_time``.
        """
        if u is not None and g is not None and l is None and H is None and C is None:
            # a step's vectors (the tracker's): no dict of changes to fill
            self.update_vectors(_as_vec(g, self.n), _as_vec(u, self.m))
            return
        t0 = time.perf_counter()
        changed: dict[str, FloatArray] = {}
        if g is not None:
            self.g = _as_vec(g, self.n)
            changed["g"] = self.g
        if l is not None:
            self.l = _clip_inf(_as_vec(l, self.m))
            self._l_has_nan = bool(np.isnan(self.l).any())
            changed["l"] = self.l
        if u is not None:
            self.u = _clip_inf(_as_vec(u, self.m))
            changed["u"] = self.u
        if H is not None:
            Hm = _mat("H", H, (self.n, self.n))
            self.H = 0.5 * (Hm + Hm.T)
            changed["H"] = self.H
        if C is not None:
            self.C = self._checked_C(C)
            changed["C"] = self.C
        self._apply_update(changed)
        self._setup_time += time.perf_counter() - t0

    def update_vectors(self, g: FloatArray, u: FloatArray) -> None:
        """``update(g=g, u=u)`` for float64 arrays of shapes ``(n,)`` and ``(m,)``, unchecked.

        For a caller that made the vectors itself (e.g. the safety filter's QP, from its own
        buffers): the shapes and dtype are not checked again; ``u`` is still clipped to
        ``+-INF`` (a copy, so the caller may reuse its buffer).
        """
        t0 = time.perf_counter()
        self.g = g
        self.u = u = _clip_inf(u)
        self._apply_gu(g, u)
        self._setup_time += time.perf_counter() - t0

    def prevalidate_C(self, mats: list[FloatArray]) -> None:  # noqa: N802
        """Check constraint matrices once that the caller will pass to :meth:`update` again.

        Every matrix is validated now (as :meth:`update` does); a later ``update(C=M)`` with
        one of these very objects then skips the check. The caller promises not to modify them
        in place (e.g. the tracker's rows of each safe set, sent again at every switch).
        Replaces the matrices given before.

        Raises
        ------
        QPError
            For a matrix of the wrong shape or with non-finite entries.
        """
        checked = [_mat("C", M, (self.m, self.n)) for M in mats]
        self._known_C = {id(M): M for M in checked}

    def _checked_C(self, C: ArrayLike) -> FloatArray:  # noqa: N802, N803
        """``C`` validated (:func:`_mat`) unless it is one of :meth:`prevalidate_C`'s."""
        known = self._known_C
        if known is not None and known.get(id(C)) is C:
            return C  # type: ignore[return-value]
        return _mat("C", C, (self.m, self.n))

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        raise NotImplementedError

    def _apply_gu(self, g: FloatArray, u: FloatArray) -> None:
        """``_apply_update({"g": g, "u": u})``: a backend may take a step's two vectors directly."""
        self._apply_update({"g": g, "u": u})

    def reset_warm_start(self) -> None:
        """Forget the previous solution: the next solve is cold."""
        raise NotImplementedError

    def solve(self) -> QPSolution:
        """Solve with the current data (never raises for a solver failure)."""
        raise NotImplementedError
