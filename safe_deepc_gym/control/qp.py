"""Dense QP machinery: a persistent ProxQP solver, a qpsolvers slow path, and :class:`QPSolution`.

All solvers here solve the *box-form* dense QP

    minimize    1/2 x^T H x + g^T x
    subject to  l <= C x <= u,

the form ProxQP uses natively (use ``l_i = -INF`` or ``u_i = +INF`` for one-sided rows; padding
rows are zero rows with ``l = -INF, u = +INF``). The matrix structure (``n``, number of rows) is
fixed at construction; only the values change.

:class:`PersistentDenseQP` (ProxQP dense backend, the default of the controllers) is built once
(``init``) and updated every step (``update`` of the changing vectors, occasionally of ``C`` or
``H``) and warm-started from the previous solution. Guard against a ProxQP 0.8 issue: a
warm-started solve before any cold solve can return NaN. The wrapper therefore always solves cold
the first time (and after :meth:`PersistentDenseQP.reset_warm_start`), and re-solves cold whenever
a warm-started result contains NaN or is not solved.

:class:`QpsolversQP` has the same ``update``/``solve`` interface but rebuilds a
:class:`qpsolvers.Problem` on every call (slow path for backend choice and cross-checks).

Reuse (e.g. a DeePC safety filter): assemble ``H, g, C, l, u`` from the affine behavioural maps of
:class:`safe_deepc_gym.control.deepc.AffineDeePC`, create ``PersistentDenseQP(H, C, l, u, g)``
once, then per step call ``qp.update(g=..., l=..., u=...)`` and ``sol = qp.solve()``; check
``sol.found`` and ``sol.primal_residual`` before using ``sol.x``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

__all__ = [
    "INF",
    "ActiveSetDenseQP",
    "DaqpDenseQP",
    "PersistentDenseQP",
    "QPError",
    "QPSolution",
    "QpsolversQP",
    "make_dense_qp",
]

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
        ``"closest_primal_feasible"``, ``"nan"``, ``"error"`` or ``"not_run"``.
    found : bool
        ``status == "solved"`` and ``x`` finite.
    objective : float
        ``1/2 x^T H x + g^T x`` (``nan`` if no ``x``).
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
    return a


def _mat(name: str, M: ArrayLike, shape: tuple[int, int]) -> FloatArray:
    a = np.asarray(M, dtype=np.float64)
    if a.shape != shape:
        raise QPError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise QPError(f"{name} has non-finite entries; replace them by numbers")
    return a


def primal_residual(C: FloatArray, l: FloatArray, u: FloatArray, x: FloatArray) -> float:  # noqa: E741
    """Largest violation of ``l <= C x <= u`` (0 when feasible)."""
    if C.shape[0] == 0:
        return 0.0
    cx = C @ x
    return float(max(0.0, np.max(cx - u), np.max(l - cx)))


def _check_data(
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


def _record_update(
    qp: Any,
    pending: dict[str, FloatArray],
    g: ArrayLike | None,
    l: ArrayLike | None,  # noqa: E741
    u: ArrayLike | None,
    H: ArrayLike | None,  # noqa: N803
    C: ArrayLike | None,  # noqa: N803
) -> None:
    """Store new QP data on ``qp`` (shapes checked, bounds clipped to +-INF, H symmetrised).

    Every changed item is also put in ``pending`` for the backend's next update.
    """
    if g is not None:
        qp.g = np.asarray(g, dtype=np.float64).reshape(qp.n)
        pending["g"] = qp.g
    if l is not None:
        qp.l = np.clip(np.asarray(l, dtype=np.float64).reshape(qp.m), -INF, INF)
        pending["l"] = qp.l
    if u is not None:
        qp.u = np.clip(np.asarray(u, dtype=np.float64).reshape(qp.m), -INF, INF)
        pending["u"] = qp.u
    if H is not None:
        Hm = _mat("H", H, (qp.n, qp.n))
        qp.H = 0.5 * (Hm + Hm.T)
        pending["H"] = qp.H
    if C is not None:
        qp.C = _mat("C", C, (qp.m, qp.n))
        pending["C"] = qp.C


def _kkt_residuals(
    qp: Any, x: FloatArray, z: FloatArray
) -> tuple[float, float, FloatArray, FloatArray, FloatArray]:
    """KKT residuals of ``(x, z)`` on ``qp``'s box-form data, computed from the data alone.

    Returns
    -------
    primal : float
        Largest violation of ``l <= C x <= u`` (0 when feasible).
    stationarity : float
        ``||H x + g + C^T z||_inf`` relative to ``max(1, ||g||_inf)``.
    su, sl : ndarray
        Slacks ``u - C x`` and ``C x - l``.
    hx : ndarray
        ``H x`` (for the objective).
    """
    cx = qp.C @ x
    su = qp.u - cx
    sl = cx - qp.l
    primal = max(0.0, -float(min(su.min(), sl.min()))) if qp.m else 0.0
    hx = qp.H @ x
    stat = float(np.abs(hx + qp.g + qp.C.T @ z).max()) / max(1.0, float(np.abs(qp.g).max()))
    return primal, stat, su, sl, hx


class _DenseQP:
    """Bookkeeping shared by the solver objects: validated data and :meth:`update`.

    Subclasses set ``n, m, H, C, l, u, g`` (:func:`_check_data`) and ``_setup_time`` and
    implement ``_apply_update(changed)``, which receives the validated changed items.
    """

    n: int
    m: int
    H: FloatArray
    C: FloatArray
    l: FloatArray  # noqa: E741
    u: FloatArray
    g: FloatArray
    _setup_time: float = 0.0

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
        t0 = time.perf_counter()
        changed: dict[str, FloatArray] = {}
        _record_update(self, changed, g, l, u, H, C)
        self._apply_update(changed)
        self._setup_time += time.perf_counter() - t0

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        raise NotImplementedError


class PersistentDenseQP(_DenseQP):
    """ProxQP dense solver built once and updated/warm-started every step.

    Parameters
    ----------
    H : array_like, shape (n, n)
        Symmetric positive semidefinite Hessian.
    C : array_like, shape (m, n)
        Inequality matrix (``m`` fixed for the object's life; pad unused rows with zeros).
    l, u : array_like, shape (m,)
        Bounds (use ``-INF`` / ``INF`` for absent ones).
    g : array_like, shape (n,), optional
        Linear term (zeros by default).
    eps_abs, eps_rel : float
        ProxQP stopping tolerances.
    max_iter : int
        Iteration limit.
    warm_start : bool
        Warm-start from the previous result after the first (cold) solve.
    verbose : bool

    Notes
    -----
    ``update`` only records new values; they are passed to ProxQP in one ``update`` call right
    before the next solve, so several updates per step cost one call. ``setup_time`` of the next
    :class:`QPSolution` includes that call.
    """

    solver_name = "proxsuite"

    def __init__(
        self,
        H: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        l: ArrayLike,  # noqa: E741
        u: ArrayLike,
        g: ArrayLike | None = None,
        *,
        eps_abs: float = 1e-7,
        eps_rel: float = 0.0,
        max_iter: int = 2000,
        warm_start: bool = True,
        verbose: bool = False,
    ) -> None:
        try:
            import proxsuite
        except ImportError as e:  # pragma: no cover - proxsuite is a dependency
            raise QPError("proxsuite is not installed: pip install proxsuite") from e
        self._proxsuite = proxsuite
        t0 = time.perf_counter()
        self.n, self.m, self.H, self.C, self.l, self.u, self.g = _check_data(H, C, l, u, g)
        n, m = self.n, self.m
        self.warm_start = bool(warm_start)
        self._qp = proxsuite.proxqp.dense.QP(n, 0, m)
        s = self._qp.settings
        s.eps_abs = float(eps_abs)
        s.eps_rel = float(eps_rel)
        s.max_iter = int(max_iter)
        s.verbose = bool(verbose)
        s.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
        self._qp.init(self.H, self.g, None, None, self.C, self.l, self.u)
        self._has_solution = False
        self._pending: dict[str, FloatArray] = {}
        self._setup_time = time.perf_counter() - t0
        self.n_solves = 0
        self.n_cold_resolves = 0

    # ----------------------------------------------------------------- update
    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        self._pending.update(changed)  # one ProxQP update call at the next solve

    def reset_warm_start(self) -> None:
        """Forget the previous solution: the next solve is cold."""
        self._has_solution = False

    # ------------------------------------------------------------------ solve
    def _flush(self) -> None:
        if self._pending:
            self._qp.update(**self._pending, update_preconditioner=False)
            self._pending = {}

    def _run(self, warm: bool) -> None:
        ig = self._proxsuite.proxqp.InitialGuess
        self._qp.settings.initial_guess = (
            ig.WARM_START_WITH_PREVIOUS_RESULT if warm else ig.NO_INITIAL_GUESS
        )
        self._qp.solve()

    def solve(self) -> QPSolution:
        """Solve with the current data.

        Returns
        -------
        QPSolution
            Never raises for solver failures; inspect ``found``/``status``.
        """
        t0 = time.perf_counter()
        self._flush()
        setup = self._setup_time + (time.perf_counter() - t0)
        self._setup_time = 0.0
        t1 = time.perf_counter()
        warm = self.warm_start and self._has_solution
        try:
            self._run(warm)
            status, x = self._status_x()
            if warm and (status != "solved"):
                # ProxQP 0.8 can return NaN / stall from a bad warm start: retry cold
                self.n_cold_resolves += 1
                warm = False
                self._run(False)
                status, x = self._status_x()
        except Exception as e:  # noqa: BLE001 - a solver crash must not stop the loop
            return QPSolution(
                None, status="error", solver=self.solver_name, setup_time=setup,
                solve_time=time.perf_counter() - t1, extras={"exception": repr(e)},
            )
        solve_time = time.perf_counter() - t1
        self.n_solves += 1
        res = self._qp.results
        found = status == "solved"
        self._has_solution = found
        if x is None:
            return QPSolution(None, status=status, solver=self.solver_name, setup_time=setup,
                              solve_time=solve_time, iterations=int(res.info.iter))
        obj = float(0.5 * x @ self.H @ x + self.g @ x)
        return QPSolution(
            x=x,
            z=np.array(res.z),
            status=status,
            found=found,
            objective=obj,
            primal_residual=primal_residual(self.C, self.l, self.u, x),
            dual_residual=float(res.info.dua_res),
            iterations=int(res.info.iter),
            setup_time=setup,
            solve_time=solve_time,
            solver=self.solver_name,
            warm_started=warm,
        )

    def _status_x(self) -> tuple[str, FloatArray | None]:
        out = self._proxsuite.proxqp.QPSolverOutput
        res = self._qp.results
        st = res.info.status
        x = np.array(res.x)
        if not np.all(np.isfinite(x)):
            return "nan", None
        names = {
            out.PROXQP_SOLVED: "solved",
            out.PROXQP_MAX_ITER_REACHED: "max_iter",
            out.PROXQP_PRIMAL_INFEASIBLE: "primal_infeasible",
            out.PROXQP_DUAL_INFEASIBLE: "dual_infeasible",
            out.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE: "closest_primal_feasible",
            out.PROXQP_NOT_RUN: "not_run",
        }
        return names.get(st, str(st)), x


def _dposv() -> Any:
    """LAPACK ``dposv`` (Cholesky solve of a small SPD system), imported once."""
    global _DPOSV
    if _DPOSV is None:
        from scipy.linalg.lapack import dposv

        _DPOSV = dposv
    return _DPOSV


_DPOSV: Any = None


def _fallback_solve(owner: Any, setup: float, t1: float) -> QPSolution:
    """Solve ``owner``'s current data with its persistent ProxQP fallback (counted).

    ``owner`` has ``_fallback`` (:class:`PersistentDenseQP`), ``_fb_pending`` (data recorded
    since the fallback's last solve) and ``n_fallbacks``.
    """
    owner.n_fallbacks += 1
    if owner._fb_pending:
        owner._fallback.update(**owner._fb_pending)
        owner._fb_pending = {}
    sol: QPSolution = owner._fallback.solve()
    sol.setup_time += setup
    sol.solve_time = time.perf_counter() - t1
    sol.extras["active_set_fallback"] = True
    return sol


class ActiveSetDenseQP(_DenseQP):
    """Warm-started dual active-set solver for small dense strictly convex QPs, ProxQP fallback.

    Same interface as :class:`PersistentDenseQP` (``update``/``solve``/``reset_warm_start``).
    Needs ``H`` positive definite (checked by a Cholesky factorisation; otherwise every solve
    goes to ProxQP). The iteration is Goldfarb and Idnani's dual method (Math. Programming 27,
    1983) written on the precomputed ``K = C H^-1 C^T``: each solve starts from the previous
    active set (the largest independent part of it whose multipliers are >= 0, a dual-feasible
    start), then repeatedly raises the multiplier of the most violated row; an active row whose
    multiplier reaches zero first is dropped (a partial step), which is also how rows that are
    linearly dependent on the active ones (degenerate vertices, parallel rows) are handled. In a
    receding-horizon loop the active set rarely changes between steps, so a solve is usually
    one small linear solve and a few matrix-vector products -- no per-call solver set-up.

    Every returned solution is certified: the result is accepted only with multipliers of the
    right sign (``dual_tol``, relative), primal violation ``<= 10 tol`` and the stationarity
    residual ``||H x + g + C^T z||_inf <= stat_tol max(1, ||g||_inf)`` (1e-8), all computed on
    the returned ``x``; otherwise (infeasible data, iteration limit, numerical trouble) the same
    data go to a persistent :class:`PersistentDenseQP` (``solver`` of the result
    ``"proxsuite"``, counted in ``n_fallbacks``).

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

    def __init__(
        self,
        H: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        l: ArrayLike,  # noqa: E741
        u: ArrayLike,
        g: ArrayLike | None = None,
        *,
        tol: float = 1e-7,
        max_iter: int | None = None,
        **proxsuite_options: Any,
    ) -> None:
        t0 = time.perf_counter()
        self.n, self.m, self.H, self.C, self.l, self.u, self.g = _check_data(H, C, l, u, g)
        m = self.m
        if not tol > 0:
            raise QPError(f"tol must be > 0, got {tol}")
        self.tol = float(tol)
        self.dual_tol = 1e-11
        self.stat_tol = 1e-8
        self._dep_tol = 1e-10  # relative Schur complement of a dependent row
        self.max_iter = int(2 * m + 10 if max_iter is None else max_iter)
        self._fallback = PersistentDenseQP(self.H, self.C, self.l, self.u, self.g,
                                           **proxsuite_options)
        self._c_cache: dict[int, tuple[Any, FloatArray, FloatArray]] = {}
        self._last_residual = 0.0
        self._last_objective = float("nan")
        self._factor_H()
        self._factor_C()
        self._active: list[int] = []  # doubled row indices (>= m: lower bounds)
        self._fb_pending: dict[str, FloatArray] = {}
        self._setup_time = time.perf_counter() - t0
        self.n_solves = 0
        self.n_fallbacks = 0
        self.n_cold_resolves = 0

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
        assert self._Hinv is not None
        C2 = np.vstack([self.C, -self.C])
        self._HiCt2 = self._Hinv @ C2.T
        K2 = C2 @ self._HiCt2
        self._K2 = 0.5 * (K2 + K2.T)
        if key is not None and len(self._c_cache) < 256:
            self._c_cache[id(key)] = (key, self._HiCt2, self._K2)

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        """``H`` or ``C`` changes refactorise (a ``C`` seen before reuses its factors)."""
        self._fb_pending.update(changed)
        if "H" in changed:
            self._c_cache.clear()
            self._factor_H()
            self._factor_C()
        if "C" in changed:
            self._factor_C(key=changed["C"])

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

    def reset_warm_start(self) -> None:
        """Forget the previous active set (and the fallback's warm start)."""
        self._active = []
        self._fallback.reset_warm_start()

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

    def _active_set_solve(self) -> tuple[FloatArray, FloatArray] | None:
        """KKT point ``(x, z)`` from the warm-started dual (Goldfarb-Idnani) iteration.

        Invariant: ``x = x0 - H^-1 C_A^T lam_A`` is the minimiser subject to the active rows
        ``A`` (linearly independent, ``lam_A >= 0``). Each iteration picks the most violated
        row ``p`` and raises its multiplier: the step moves ``x`` along ``H^-1 n_p`` projected
        onto the active rows. A full step makes ``p`` active; a partial step (an active
        multiplier reaches 0 first) drops that row and continues with ``p`` -- which is also
        how a ``p`` linearly dependent on the active rows (degenerate vertex, duplicated or
        parallel rows) is handled. ``None``: not strictly convex, infeasible, or no
        convergence within ``max_iter`` (the caller falls back to ProxQP).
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
                return self._certify(x, ia, lam)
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
                    # or p's violation is rounding at a degenerate vertex (certify decides)
                    x = x0 - self._HiCt2[:, ia] @ lam if act else x0
                    return self._certify(x, ia, lam)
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

    def _certify(self, x: FloatArray, ia: NDArray[np.intp], lam: FloatArray
                 ) -> tuple[FloatArray, FloatArray] | None:
        """Accept ``(x, z)`` only if primal feasibility and stationarity hold on ``x`` itself."""
        m = self.m
        if ia.size and float(lam.min()) < -self.dual_tol * max(1.0, float(np.abs(lam).max())):
            return None
        lam2 = np.zeros(2 * m)
        if ia.size:
            lam2[ia] = np.maximum(lam, 0.0)
        z = lam2[:m] - lam2[m:]
        # stationarity checked explicitly: H^-1 is inexact when H is ill-conditioned
        res, stat, _, _, hx = _kkt_residuals(self, x, z)
        if not (res <= 10.0 * self.tol and stat <= self.stat_tol):
            return None
        self._active = [int(j) for j in ia]
        self._last_residual = res
        self._last_objective = float(0.5 * x @ hx + self.g @ x)
        return x, z

    def solve(self) -> QPSolution:
        """Solve with the current data (active set first, then ProxQP if not certified)."""
        setup = self._setup_time
        self._setup_time = 0.0
        t1 = time.perf_counter()
        warm = bool(self._active)
        try:
            res = self._active_set_solve()
        except Exception:  # noqa: BLE001 - any numerical trouble goes to the fallback
            res = None
        if res is not None:
            x, z = res
            self.n_solves += 1
            return QPSolution(
                x=x, z=z, status="solved", found=True,
                objective=self._last_objective,
                primal_residual=self._last_residual, dual_residual=0.0,
                iterations=len(self._active), setup_time=setup,
                solve_time=time.perf_counter() - t1, solver=self.solver_name, warm_started=warm,
            )
        self._active = []
        sol = _fallback_solve(self, setup, t1)
        if sol.found and sol.z is not None:
            # warm-start the next active-set solve from ProxQP's active rows
            zz = sol.z
            self._active = [int(i) for i in np.flatnonzero(zz > 1e-9)] + [
                int(i) + self.m for i in np.flatnonzero(zz < -1e-9)]
        return sol


class DaqpDenseQP(_DenseQP):
    """DAQP (dual active-set, C) through a persistent ``daqp.Model``, certified, ProxQP fallback.

    Same interface as :class:`PersistentDenseQP`. DAQP (Arnstroem, Bemporad and Axehill, IEEE
    TAC 2022) is a dual active-set method for small dense strictly convex QPs written for
    embedded MPC; the model is set up once, ``update`` passes the changed vectors (or ``H``,
    ``C``) and every solve warm-starts from the previous working set. Each result is checked
    independently of DAQP on the returned ``x`` and multipliers: primal violation
    ``<= primal_tol``, stationarity ``||H x + g + C^T z||_inf <= stat_tol max(1, ||g||_inf)``
    and the duality gap (signs and complementarity of the multipliers). Anything else (a DAQP
    status other than optimal, a failed check, an exception) goes to a persistent
    :class:`PersistentDenseQP` on the same data, counted in ``n_fallbacks``.

    Parameters
    ----------
    H, C, l, u, g
        As for :class:`PersistentDenseQP` (box form; ``+-INF`` for absent bounds).
    primal_tol : float
        DAQP's primal tolerance and the accepted violation of the check (default 1e-7).
    stat_tol : float
        Relative stationarity tolerance of the check (default 1e-7).
    iter_limit : int
        DAQP iteration limit (default 1000).
    daqp_settings : dict, optional
        Further DAQP settings (keys of ``daqp.Model().settings``). Default ``eta_prox =
        1e-9``: DAQP regularises a singular ``H`` (OPT on exact data) with proximal outer
        iterations, and this tolerance makes their result pass the stationarity check.
    **proxsuite_options
        Passed to the fallback :class:`PersistentDenseQP`.
    """

    solver_name = "daqp"

    def __init__(
        self,
        H: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        l: ArrayLike,  # noqa: E741
        u: ArrayLike,
        g: ArrayLike | None = None,
        *,
        primal_tol: float = 1e-7,
        stat_tol: float = 1e-7,
        iter_limit: int = 1000,
        daqp_settings: dict[str, float] | None = None,
        **proxsuite_options: Any,
    ) -> None:
        try:
            import daqp
        except ImportError as e:  # pragma: no cover - daqp is a dependency
            raise QPError("daqp is not installed: pip install daqp") from e
        t0 = time.perf_counter()
        self.n, self.m, self.H, self.C, self.l, self.u, self.g = _check_data(H, C, l, u, g)
        for name, val in (("primal_tol", primal_tol), ("stat_tol", stat_tol)):
            if not (np.isfinite(val) and val > 0):
                raise QPError(f"{name} must be a positive number, got {val}")
        if int(iter_limit) < 1:
            raise QPError(f"iter_limit must be >= 1, got {iter_limit}")
        self.primal_tol, self.stat_tol = float(primal_tol), float(stat_tol)
        self._model = daqp.Model()
        known = set(self._model.settings)
        extra = dict(daqp_settings or {})
        unknown = sorted(set(extra) - known)
        if unknown:
            raise QPError(f"unknown DAQP settings {unknown}; valid keys: {sorted(known)}")
        self._settings = {"primal_tol": self.primal_tol, "iter_limit": int(iter_limit),
                          "eta_prox": 1e-9, **extra}
        self._fallback = PersistentDenseQP(self.H, self.C, self.l, self.u, self.g,
                                           **proxsuite_options)
        self._setup_model()
        self._pending: dict[str, FloatArray] = {}
        self._fb_pending: dict[str, FloatArray] = {}
        self._setup_time = time.perf_counter() - t0
        self.n_solves = 0
        self.n_fallbacks = 0
        self.n_cold_resolves = 0

    def _setup_model(self) -> None:
        """(Re)build the DAQP workspace from the current data: the next solve is cold."""
        self._model.setup(self.H, self.g, self.C, self.u, self.l,
                          np.zeros(self.m, dtype=np.int32))
        self._model.settings = self._settings
        self._cold = True

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        self._pending.update(changed)  # DAQP's model at the next solve
        self._fb_pending.update(changed)  # the fallback's, if it is needed

    def reset_warm_start(self) -> None:
        """Forget the working set (the next DAQP solve is cold) and the fallback's warm start."""
        self._pending = {}
        self._setup_model()
        self._fallback.reset_warm_start()

    def _flush(self) -> None:
        p = self._pending
        if p:
            self._model.update(H=p.get("H"), f=p.get("g"), A=p.get("C"), bupper=p.get("u"),
                               blower=p.get("l"))
            self._pending = {}

    def _check(self, x: FloatArray, z: FloatArray) -> tuple[float, float] | None:
        """``(primal residual, objective)`` if ``(x, z)`` passes the KKT check, else ``None``.

        Primal: ``l - tol <= C x <= u + tol``. Dual and complementarity: the duality gap
        ``sum_i z_i^+ (u - C x)_i + z_i^- (C x - l)_i`` (a multiplier on an absent bound makes
        it huge). Stationarity: ``||H x + g + C^T z||_inf``. NaNs fail every comparison.
        """
        res, stat, su, sl, hx = _kkt_residuals(self, x, z)
        if not res <= self.primal_tol:
            return None
        zp = np.maximum(z, 0.0)
        gap = float(zp @ su - (z - zp) @ sl)
        tol = self.stat_tol
        if not (stat <= tol and gap <= tol * max(1.0, float(np.abs(self.g).max()))
                * max(1.0, float(np.abs(x).max()))):
            return None
        return res, float(0.5 * x @ hx + self.g @ x)

    def solve(self) -> QPSolution:
        """Solve with the current data (DAQP first, ProxQP if DAQP's result is not certified)."""
        setup = self._setup_time
        self._setup_time = 0.0
        t1 = time.perf_counter()
        ok: tuple[float, float] | None = None
        warm = not self._cold
        try:
            self._flush()
            x_, _, flag, info = self._model.solve()
            self._cold = False
            if flag == 1:
                x = np.asarray(x_, dtype=np.float64)
                z = np.asarray(info["lam"], dtype=np.float64)
                if x.shape == (self.n,) and z.shape == (self.m,):
                    ok = self._check(x, z)
        except Exception:  # noqa: BLE001 - any trouble goes to the fallback
            ok = None
            self._pending = {}
            self._setup_model()
        if ok is not None:
            self.n_solves += 1
            return QPSolution(
                x=x, z=z, status="solved", found=True, objective=ok[1],
                primal_residual=ok[0], dual_residual=0.0, iterations=int(info["iterations"]),
                setup_time=setup, solve_time=time.perf_counter() - t1,
                solver=self.solver_name, warm_started=warm,
            )
        self._cold = True  # DAQP's working set is not the fallback's solution's
        return _fallback_solve(self, setup, t1)


class QpsolversQP(_DenseQP):
    """Same interface as :class:`PersistentDenseQP` through :mod:`qpsolvers` (rebuilds per call).

    Parameters
    ----------
    H, C, l, u, g
        As for :class:`PersistentDenseQP`.
    solver : str
        Any name in ``qpsolvers.available_solvers`` (e.g. "clarabel", "osqp", "proxqp", "highs").
    **solver_options
        Passed to :func:`qpsolvers.solve_problem`.
    """

    def __init__(
        self,
        H: ArrayLike,  # noqa: N803
        C: ArrayLike,  # noqa: N803
        l: ArrayLike,  # noqa: E741
        u: ArrayLike,
        g: ArrayLike | None = None,
        *,
        solver: str = "clarabel",
        **solver_options: Any,
    ) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise QPError(
                f"qpsolvers backend {solver!r} is not installed; available: "
                f"{qpsolvers.available_solvers}"
            )
        self._qpsolvers = qpsolvers
        self.solver_name = solver
        self.n, self.m, self.H, self.C, self.l, self.u, self.g = _check_data(H, C, l, u, g)
        self.options = solver_options
        self.n_solves = 0

    def _apply_update(self, changed: dict[str, FloatArray]) -> None:
        """Nothing to do: the problem is rebuilt at every solve anyway."""

    def reset_warm_start(self) -> None:
        """No-op (the slow path never warm-starts)."""

    def solve(self) -> QPSolution:
        """Build a :class:`qpsolvers.Problem` from the current data and solve it."""
        t0 = time.perf_counter()
        eq = np.abs(self.u - self.l) <= 1e-12 * np.maximum(1.0, np.abs(self.u))
        up = (self.u < INF / 2) & ~eq
        lo = (self.l > -INF / 2) & ~eq
        G = np.vstack([self.C[up], -self.C[lo]])
        h = np.concatenate([self.u[up], -self.l[lo]])
        prob = self._qpsolvers.Problem(
            self.H, self.g, G if G.size else None, h if h.size else None,
            self.C[eq] if eq.any() else None, self.u[eq] if eq.any() else None,
        )
        setup = time.perf_counter() - t0
        t1 = time.perf_counter()
        try:
            sol = self._qpsolvers.solve_problem(prob, solver=self.solver_name, **self.options)
        except Exception as e:  # noqa: BLE001
            return QPSolution(None, status="error", solver=self.solver_name, setup_time=setup,
                              solve_time=time.perf_counter() - t1,
                              extras={"exception": repr(e)})
        solve_time = time.perf_counter() - t1
        self.n_solves += 1
        x = sol.x
        if x is None or not np.all(np.isfinite(x)):
            return QPSolution(None, status="primal_infeasible" if x is None else "nan",
                              solver=self.solver_name, setup_time=setup, solve_time=solve_time)
        x = np.asarray(x, dtype=np.float64)
        z = None
        if sol.z is not None and len(sol.z) == int(up.sum() + lo.sum()) and not eq.any():
            z = np.zeros(self.m)
            z[up] += sol.z[: int(up.sum())]
            z[lo] -= sol.z[int(up.sum()):]
        return QPSolution(
            x=x,
            z=z,
            status="solved" if sol.found is not False else "not_found",
            found=sol.found is not False,
            objective=float(0.5 * x @ self.H @ x + self.g @ x),
            primal_residual=primal_residual(self.C, self.l, self.u, x),
            setup_time=setup,
            solve_time=solve_time,
            solver=self.solver_name,
        )


def make_dense_qp(
    H: ArrayLike,  # noqa: N803
    C: ArrayLike,  # noqa: N803
    l: ArrayLike,  # noqa: E741
    u: ArrayLike,
    g: ArrayLike | None = None,
    *,
    solver: str = "proxsuite",
    **options: Any,
) -> PersistentDenseQP | ActiveSetDenseQP | DaqpDenseQP | QpsolversQP:
    """Create the solver object for ``solver``.

    Parameters
    ----------
    H, C, l, u, g
        QP data in box form.
    solver : str
        ``"proxsuite"`` (persistent, warm-started; default), ``"active_set"``
        (:class:`ActiveSetDenseQP`: warm-started dual active set, certified, ProxQP fallback)
        ``"daqp"`` (:class:`DaqpDenseQP`: persistent DAQP model, warm-started, certified,
        ProxQP fallback) or a :mod:`qpsolvers` backend name (slow path).
    **options
        Solver settings (``eps_abs``, ``max_iter``, ... for ProxQP; backend options otherwise).

    Returns
    -------
    PersistentDenseQP, ActiveSetDenseQP, DaqpDenseQP or QpsolversQP
    """
    if solver == "proxsuite":
        return PersistentDenseQP(H, C, l, u, g, **options)
    if solver == "active_set":
        return ActiveSetDenseQP(H, C, l, u, g, **options)
    if solver == "daqp":
        return DaqpDenseQP(H, C, l, u, g, **options)
    return QpsolversQP(H, C, l, u, g, solver=solver, **options)
