"""The DeePC safety filter's QP: the closest input to a proposal with a safe N-step prediction.

Problem at every step ``t`` (the reduced exact DeePC of :mod:`safe_deepc_gym.control.deepc`)::

    min  ||u_{0|t} - u_p||^2 + w_u sum_{k>=1} ||u_{k|t} - u_stop||^2 + W s + s^2
    s.t. behavioural model H g = [u_ini; y_ini; u; y]     (u_ini, y_ini: the last T_ini samples)
         u_{k|t} in U                                    k = 0..N-n_t-1
         F y_{k|t} <= h + s                              k = 1..N-n_t   (positions, safe set S)
         u_{k|t} = u_stop                                k = N-n_t..N-1 (terminal equilibrium)
         y_{N-n_t|t} = ... = y_{N|t}                                    (the robot has stopped)
         0 <= s <= s_max                                                (soft part of the margin)

``y_ini`` ends with the measured ``y_t``; ``y_{1..N|t}`` follow ``u_{0..N-1|t}``. ``w_u`` is a
tiny weight that makes the minimiser unique without acting on ``u_{0|t}``.

Reduction: for given future inputs the model's ``g`` minimises its regularisation (closed-form
KKT), which gives a linear predictor ``y = Py_theta theta + Py_u u``; the terminal equalities
are eliminated by a null-space parametrisation of the free inputs, ``v = K theta + k + Z xi``.
The QP in ``xi`` (and ``s``) has inequality rows only, and a new safe set changes only their
upper bounds, so the solver's factorisation is reused. Terminal equilibrium makes the filter
recursively feasible: the previous plan shifted by one step, followed by ``u_stop``, is feasible
at the next step in the same set (exact data).

Soft margin: ``s`` widens every facet of a box set; with the exact L1 weight
``W = SOFT_MARGIN_WEIGHT`` it is 0 whenever the margin-tightened QP is feasible, and
``s_max = (margin - HARD_MARGIN) / sqrt(n_pos)`` keeps ``d_min + HARD_MARGIN`` (1 mm) from every
obstacle (a box corner moves by ``s sqrt(n_pos)``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from safe_deepc_gym._linalg import pinv_and_null
from safe_deepc_gym._typing import F64, FloatArray
from safe_deepc_gym.control import filter_certificate as fcert
from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import (
    INF,
    ActiveSetDenseQP,
    DaqpDenseQP,
    PersistentDenseQP,
    QPSolution,
    QpsolversQP,
    make_dense_qp,
)
from safe_deepc_gym.data.excitation import estimate_order, select_rank
from safe_deepc_gym.data.iodata import IOData

__all__ = ["FILTER_SOLVERS", "HARD_MARGIN", "SOFT_MARGIN_WEIGHT", "FilterQP", "SafetyFilterError",
           "check_solver", "filter_model", "slack_bound"]


class SafetyFilterError(ValueError):
    """Invalid safety-filter configuration or environment."""


#: Part of the margin that is always a hard constraint (m): covers the solver tolerances.
HARD_MARGIN = 1e-3
#: Weight of the soft-margin slack (objective units per m, an exact L1 penalty: the objective
#: ``||u_0 - u_p||^2`` is at most a few units, so a slack only appears when the tightened QP is
#: infeasible).
SOFT_MARGIN_WEIGHT = 1e4
#: QP solvers of :mod:`safe_deepc_gym.control.qp` the filter accepts.
FILTER_SOLVERS = ("daqp", "active_set", "proxsuite")


def check_solver(solver: str) -> str:
    """``solver`` if it is one of :data:`FILTER_SOLVERS`, else :class:`SafetyFilterError`."""
    if solver not in FILTER_SOLVERS:
        raise SafetyFilterError(
            f"solver must be 'daqp', 'active_set' or 'proxsuite', got {solver!r}")
    return solver


def slack_bound(margin: float, n_pos: int) -> float:
    """Largest facet widening of a box set that keeps ``HARD_MARGIN`` of ``margin`` (m)."""
    return max(0.0, margin - HARD_MARGIN) / math.sqrt(n_pos)


def filter_model(data: IOData, T_ini: int, N: int, *, model_order: str | int | None,  # noqa: N803
                 robust: bool | None, lambda_sigma: float, output_indices: tuple[int, ...],
                 check: bool) -> tuple[BehavioralModel, AffineDeePC, bool]:
    """The behavioural model of the data, rank-truncated, and its reduced parametrisation.

    Parameters
    ----------
    model_order : "auto", int or None
        ``"auto"``: rank at the largest singular-value gap beyond ``n_u (T_ini + N)`` (exact
        data: the numerical rank); an int ``n_x``: rank ``n_u (T_ini + N) + n_x``; None: the
        numerical rank.
    robust : bool or None
        ROPT slack on ``y_ini`` instead of the exact OPT elimination; None: robust iff the data
        have no exact low rank (noisy data).

    Returns
    -------
    model, parametrisation, robust
        The (truncated) :class:`BehavioralModel`, its :class:`AffineDeePC` for the positions
        ``output_indices`` and whether the robust form was used.

    Raises
    ------
    SafetyFilterError
        If the data do not let the ``N`` future inputs vary freely.
    DataError
        From the model's data checks (``check``).
    """
    model = BehavioralModel(data, T_ini, N, check=check)
    L = T_ini + N
    if model_order is not None:
        if model_order == "auto":
            r = select_rank(model.singular_values, data.n_u * L)
        else:
            r = data.n_u * L + int(model_order)
        s = model.singular_values
        if r < model.rank:
            rtol = float(np.sqrt(s[r - 1] * s[r]) / s[0])
            model = BehavioralModel(data, T_ini, N, check=False, rank_rtol=rtol)
    if robust is None:  # exact (noise-free) data have a low-rank Hankel matrix
        robust = estimate_order(data, L) is None
    aff: AffineDeePC = model.parametrize(
        robust=bool(robust), lambda_g=0.0, lambda_sigma=lambda_sigma,
        output_components=output_indices)
    if aff.n_omega < data.n_u * N:
        raise SafetyFilterError(
            f"the data do not let the N={N} future inputs vary freely (n_omega="
            f"{aff.n_omega} < n_u N = {data.n_u * N}): collect more exciting data (T_data)"
        )
    return model, aff, bool(robust)


class FilterQP:
    """The filter QP of one behavioural model, input set and safe-set shape; its solver.

    Parameters
    ----------
    aff : AffineDeePC
        Reduced parametrisation of the model (:func:`filter_model`).
    Fu, fu : ndarray
        Input set ``U = {u : Fu u <= fu}``.
    F : ndarray, shape (m, n_pos)
        Facet normals of every safe set ``{y_pos : F y_pos <= h}`` (only ``h`` changes).
    stop_input : ndarray, shape (n_u,)
        The equilibrium input ``u_stop``.
    N, n_terminal : int
        Horizon and number ``n_t`` of final stop inputs.
    u_reg : float
        ``w_u``.
    soft_margin_max : float
        ``s_max`` (0: no slack variable, the margin is all hard).
    solver : {"daqp", "active_set", "proxsuite"}
        Solver object of :func:`safe_deepc_gym.control.qp.make_dense_qp`.
    solver_options : dict, optional
        Settings overriding the filter's defaults (:meth:`solver_settings`).

    Attributes
    ----------
    certificate : BrakingCertificate
        The closed-form certificate of a proposal (same predictor and sets).
    """

    def __init__(self, aff: AffineDeePC, Fu: FloatArray, fu: FloatArray, F: FloatArray,  # noqa: N803
                 stop_input: FloatArray, *, N: int, n_terminal: int, u_reg: float,  # noqa: N803
                 soft_margin_max: float = 0.0, solver: str = "daqp",
                 solver_options: dict[str, Any] | None = None) -> None:
        nu, nt, npos = Fu.shape[1], n_terminal, F.shape[1]
        self.N, self.n_u, self.F = N, nu, F
        self.soft_margin_max = float(soft_margin_max)
        self.solver, self.solver_options = check_solver(solver), dict(solver_options or {})
        # future inputs as decision variables: for given u_f, omega minimises the model's
        # regularisation (ROPT: lambda_sigma ||sigma||^2) subject to Au (omega) = u_f (KKT,
        # closed form; the inverse for exact data), hence the predictor
        # y = Py_theta theta + Py_u u_f of the behavioural model (exact on LTI data)
        A, no = aff.Au_omega, aff.n_omega
        K = np.block([[2.0 * aff.H_omega, A.T], [A, np.zeros((nu * N, nu * N))]])
        Kp = np.linalg.pinv(K, rcond=1e-12)[:no]
        W = Kp[:, no:]  # omega = W (u_f - Au_theta theta) - Kp[:, :no] 2 H_theta theta
        W_th = -W @ aff.Au_theta - 2.0 * Kp[:, :no] @ aff.H_theta
        Py_u = aff.Ay_omega @ W
        Py_th = aff.Ay_theta + aff.Ay_omega @ W_th
        nv = nu * (N - nt)  # free inputs u_0 .. u_{N-nt-1}; the last nt are the stop input
        stop_t = np.tile(stop_input, nt)
        Yv, y_c = Py_u[:, :nv], Py_u[:, nv:] @ stop_t  # y = Py_th theta + Yv v + y_c
        D = fcert.stack_diff(nt, N, npos)
        Ep, Zt, _ = pinv_and_null(D @ Yv, 1e-9, floor=max(float(np.abs(Yv).max()), 1e-300))
        # v = K_th theta + k_c + Zt xi satisfies the terminal equalities
        K_th = -Ep @ (D @ Py_th)
        k_c = -Ep @ (D @ y_c)
        Z0, Zr, w, nx = Zt[:nu], Zt[nu:], u_reg, Zt.shape[1]
        H = 2.0 * (Z0.T @ Z0 + w * (Zr.T @ Zr)) + 1e-10 * np.eye(nx)
        stop_r = np.tile(stop_input, N - nt - 1)
        G_theta = 2.0 * (Z0.T @ K_th[:nu] + w * Zr.T @ K_th[nu:])
        G_prop = -2.0 * Z0.T
        g_const = 2.0 * (Z0.T @ k_c[:nu] + w * Zr.T @ (k_c[nu:] - stop_r))
        Fu_v: FloatArray = np.kron(np.eye(N - nt), Fu).astype(np.float64, copy=False)
        F_b: FloatArray = np.kron(np.eye(N), F).astype(np.float64, copy=False)
        # the QP constrains y_1 .. y_{N-nt}: the terminal equalities make y_{N-nt+1..N} equal to
        # y_{N-nt} exactly (null-space parametrisation), and their duplicate rows would make the
        # active set degenerate (more active rows than variables when the robot is pinned)
        self._n_out_blocks = N - nt
        F_q = F_b[: (N - nt) * F.shape[0]]
        Yth_full, yc_full = Py_th + Yv @ K_th, Yv @ k_c + y_c
        C = np.vstack([Fu_v @ Zt, F_q @ Yv @ Zt])
        D_theta = np.vstack([Fu_v @ K_th, F_q @ Yth_full])
        n_in = Fu_v.shape[0]
        self._rows_out = slice(n_in, n_in + F_q.shape[0])
        ub_const = np.concatenate([np.tile(fu, N - nt) - Fu_v @ k_c,
                                   np.full(F_q.shape[0], INF)])
        self._ub_out_const = -(F_q @ yc_full)
        lb_const = np.full(C.shape[0], -INF)
        if self.soft_margin_max > 0.0:
            # soft part of the margin: one slack s in [0, s_max] (last QP variable) widens every
            # facet of the set, exact L1 penalty (weight SOFT_MARGIN_WEIGHT) plus s^2 for a
            # strictly convex QP: s = 0 whenever the margin-tightened QP is feasible
            ns = C.shape[0]
            H = np.block([[H, np.zeros((nx, 1))], [np.zeros((1, nx)), np.full((1, 1), 2.0)]])
            col = np.zeros((ns, 1))
            col[self._rows_out] = -1.0
            C = np.vstack([np.hstack([C, col]), np.eye(1, nx + 1, nx)])
            G_theta = np.vstack([G_theta, np.zeros((1, G_theta.shape[1]))])
            G_prop = np.vstack([G_prop, np.zeros((1, nu))])
            g_const = np.append(g_const, SOFT_MARGIN_WEIGHT)
            D_theta = np.vstack([D_theta, np.zeros((1, D_theta.shape[1]))])
            ub_const = np.append(ub_const, self.soft_margin_max)
            lb_const = np.append(lb_const, 0.0)
            Zt = np.hstack([Zt, np.zeros((Zt.shape[0], 1))])  # s does not move the inputs
        self._G_theta, self._G_prop, self._g_const = G_theta, G_prop, g_const
        self._D_theta, self._ub_const, self._lb_const = D_theta, ub_const, lb_const
        # recovery of the plan from xi
        self._K_th, self._k_c, self._Zt = K_th, k_c, Zt
        self._Yth_full, self._yc_full, self._Yv = Yth_full, yc_full, Yv
        self._stop_t, self._Fu, self._fu, self._nt, self._nU = stop_t, Fu, fu, nt, N * nu
        self._plan_stop = np.zeros(N * nu + Yth_full.shape[0])
        self._plan_stop[nv:N * nu] = stop_t
        self._plan_check = fcert.PlanCheck(Fu_v, np.tile(fu, N - nt), F, N=N, n_terminal=nt,
                                          n_u=nu)
        #: ``(K_th, k_c, Z)``: free inputs ``v = K_th theta + k_c + Z xi`` (no slack column),
        #: ``(Yth, yc, Yv)``: positions ``y = Yth theta + yc + Yv Z xi`` and the input rows
        #: ``(Fu_v, fu_v)`` (``Fu_v v <= fu_v``): read by the wrapper's recovery input.
        self.free_inputs = (K_th, k_c, Zt[:, :nx])
        self.predicted = (Yth_full, yc_full, Yv)
        self.input_rows = (Fu_v, np.tile(fu, N - nt))
        self.certificate = fcert.BrakingCertificate(Py_th, Yv, y_c, D, F_b, Fu_v, fu, stop_t, N=N,
                                              n_terminal=nt, n_u=nu, n_pos=npos)
        self.H, self.C, self._x_shape = H, C, (H.shape[0],)
        self._new_solver()

    # ------------------------------------------------------------------ solver
    def solver_settings(self) -> dict[str, Any]:
        """The solver settings: the filter's defaults updated by ``solver_options``."""
        solver = self.solver
        # the ProxQP fallback mostly meets infeasible QPs: a short iteration budget
        fb = {"eps_abs": 1e-8 if solver != "proxsuite" else 1e-9, "max_iter": 200}
        if solver == "daqp":  # an infeasible QP confirmed by a cold DAQP solve, not ProxQP
            return {"primal_tol": 1e-7, "confirm_infeasible": True, **fb, **self.solver_options}
        if solver == "active_set":
            # max_iter is the active-set solver's own limit here (rows added per solve)
            return {"eps_abs": 1e-8, "tol": 1e-7, "max_iter": 30, **self.solver_options}
        return {**fb, **self.solver_options}

    def _new_solver(self) -> None:
        # prepare()'s D_theta theta (its output rows), ub without h; solve()'s ub (its output rows)
        # and h over them, kept for a read-only h owning its data; a new solver needs a prepare()
        self._prepared, self._off = False, np.zeros(self.C.shape[0])
        self._off_out = self._off[self._rows_out]
        ro = self._rows_out  # ub without h: prepare()'s one subtraction; _fresh: ub_out holds it
        self._ub_pre = np.concatenate([self._ub_const[:ro.start], self._ub_out_const,
                                       self._ub_const[ro.stop:]])
        self._ub_step, self._fresh = np.zeros(self.C.shape[0]), False
        self._ub_out, self._h_rows = self._ub_step[ro], np.zeros(self._off_out.size)
        self._h_of: FloatArray | None = None
        w = self._w = self._plan_stop.copy()  # _plan_vector's buffer: the stop inputs stay
        self._w_v, self._w_y1 = w[:self._Zt.shape[0]], w[self._nU:]  # and its views
        self._w_u, self._w_y = w[:self._nU].reshape(self.N, -1), self._w_y1.reshape(self.N, -1)
        self._qp: DaqpDenseQP | ActiveSetDenseQP | PersistentDenseQP | QpsolversQP
        self._qp = make_dense_qp(self.H, self.C, self._lb_const, self._ub_const, None,
                                 solver=self.solver, **self.solver_settings())
        if isinstance(self._qp, (DaqpDenseQP, ActiveSetDenseQP)):  # certified: the filter never
            self._qp.compute_objective = False  # reads QPSolution.objective (nan; 2 dots saved)

    @property
    def backend(self) -> DaqpDenseQP | ActiveSetDenseQP | PersistentDenseQP | QpsolversQP:
        """The solver of :mod:`safe_deepc_gym.control.qp` (counters, settings; objective: nan).

        A certified solver (DAQP, active set) here does not form ``QPSolution.objective``
        (``compute_objective = False``): the filter never reads it.
        """
        return self._qp

    def reset_warm_start(self) -> None:
        """Drop the solver's warm start (new episode, or after a failed solve)."""
        self._qp.reset_warm_start()

    # ------------------------------------------------------------------ per step
    def prepare(self, theta: FloatArray, u_p: FloatArray) -> None:
        """The QP data that depend on the history and the proposal, not on ``h`` (once a step).

        Parameters
        ----------
        theta : ndarray, shape (n_theta,)
            Initial trajectory ``[u_ini; y_ini]`` (ending with the current output).
        u_p : ndarray, shape (n_u,)
            The proposal (already in ``U``).
        """
        off = self._D_theta.dot(theta, self._off)  # into the step's buffers (update copies u)
        np.subtract(self._ub_pre, off, out=self._ub_step)  # output rows: ub_out_const - off
        self._fresh = True
        g = self._G_theta.dot(theta)  # (G_theta th + G_prop u_p) + g_const, in place
        g += self._G_prop.dot(u_p)
        g += self._g_const
        # _th_step: first_input's (the caller's array: unchanged within the step)
        self._g_step, self._th_step, self._prepared = g, theta, True

    def solve(self, h: FloatArray, slack_max: float | None = None) -> QPSolution:
        """Solve the QP prepared by :meth:`prepare` in the safe set ``F y <= h``.

        Parameters
        ----------
        h : ndarray, shape (m,)
            Offsets of the safe set.
        slack_max : float, optional
            The set's soft-margin slack bound (default ``soft_margin_max``; ignored without one).
        """
        if not self._prepared:
            raise SafetyFilterError("call FilterQP.prepare(theta, u_p) before solve()")
        if not fcert.still_fixed(h, self._h_of):  # h repeated over the N - n_t outputs
            self._h_rows = np.tile(h, self._n_out_blocks)
            self._h_of = fcert.fixed_or_none(h)
        ub_out = self._ub_out  # its output rows (ub_out_const - off) + h, in place
        if not self._fresh:  # a second set this step: the rows without h again
            np.subtract(self._ub_out_const, self._off_out, out=ub_out)
        np.add(ub_out, self._h_rows, out=ub_out)
        self._fresh = False
        if self.soft_margin_max > 0.0:
            self._ub_step[-1] = self.soft_margin_max if slack_max is None else slack_max
        self._qp.update_vectors(self._g_step, self._ub_step)  # float64, sized here
        return self._qp.solve()

    def slack(self, xi: FloatArray) -> float:
        """The soft-margin slack ``s`` of a solution (0 without a slack variable)."""
        return xi.item(-1) if self.soft_margin_max > 0.0 else 0.0  # = float(xi[-1])

    def certified_plan(self, theta: FloatArray, xi: Any, h: FloatArray,
                       slack_max: float | None = None, tol: float = 1e-6, *,
                       finite: bool = False) -> tuple[FloatArray, FloatArray] | None:
        """The plan ``(u, y)`` of a returned solution ``xi`` if it passes an independent check.

        Rebuilds the plan of ``xi`` and checks, whatever the solver reported: ``xi`` finite and
        of the right size, inputs ``u_{0..N-n_t-1}`` in ``U``, predicted positions
        ``y_{1..N}`` in ``F y <= h + s``, the slack ``s`` in ``[0, s_max]`` and the terminal
        equilibrium (``y_{N-n_t} = ... = y_N``; the last ``n_t`` inputs are ``u_stop`` by
        construction), each to within ``tol``. ``None`` when a check fails. ``finite``: ``xi``
        is known finite (``QPSolution.kkt_certified``), not tested again.
        """
        x = (xi if type(xi) is np.ndarray and xi.dtype is F64  # a solver's x as it is
             else None if xi is None else np.asarray(xi, dtype=np.float64))
        if x is None or x.shape != self._x_shape or not (
                finite or math.isfinite(x.dot(x)) or np.all(np.isfinite(x))):  # all finite
            return None
        s = self.slack(x)  # 0 is in [-tol, s_max + tol]
        if s and not -tol <= s <= (self.soft_margin_max if slack_max is None else slack_max) + tol:
            return None
        w = self._plan_vector(theta, x)
        return self._split() if self._plan_check.ok(w, h, max(s, 0.0), tol) else None

    def first_input(self, xi: FloatArray) -> FloatArray:
        """``u_{0|t}`` of the prepared step's solution ``xi`` (the first input of its plan)."""
        return self._plan_vector(self._th_step, xi)[: self.n_u].copy()

    def plan(self, theta: FloatArray, xi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Inputs ``u_{0..N-1}`` (N, n_u) and positions ``y_{1..N}`` (N, n_pos) of ``xi``."""
        self._plan_vector(theta, xi)
        return self._split()

    def _split(self) -> tuple[FloatArray, FloatArray]:
        return self._w_u.copy(), self._w_y.copy()  # the buffer's plan as two new arrays

    def _plan_vector(self, th: FloatArray, xi: FloatArray) -> FloatArray:
        """``[u_0; ...; u_{N-1}; y_1; ...; y_N]`` of ``xi`` in the buffer ``_w`` (reused)."""
        zx = self._Zt.dot(xi)
        v, y = self._w_v, self._w_y1  # free inputs and positions (the stop inputs stay)
        self._K_th.dot(th, v)  # (K_th th + k_c) + Z xi, in place (dot into v: the same sums)
        v += self._k_c
        v += zx
        self._Yth_full.dot(th, y)
        y += self._yc_full
        y += self._Yv.dot(zx)
        return self._w

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_qp": None}  # proxsuite objects do not pickle; rebuilt on load

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._new_solver()
