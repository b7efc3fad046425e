"""DeePC predictive safety filter as a Gymnasium wrapper (any agent, no model: only env data).

Problem solved at every step ``t`` (reduced exact DeePC of :mod:`safe_deepc_gym.control.deepc`,
persistent warm-started ProxQP of :mod:`safe_deepc_gym.control.qp`; nothing is re-implemented)::

    min  ||u_{0|t} - u_prop||^2 + w_u sum_{k>=1} ||u_{k|t} - u_stop||^2 + lambda_g ||g||^2
    s.t. behavioural model H g = [u_ini; y_ini; u; y]       (u_ini, y_ini: the last T_ini samples)
         u_{k|t} in U                                    k = 0..N-1
         F y_{k|t} <= h  (the active safe set S)          k = 1..N   (position components)
         u_{k|t} = u_stop                                k = N-n_t..N-1   (terminal equilibrium)
         y_{N-n_t|t} = ... = y_{N|t}                                      (the robot has stopped)

and the first input ``u_{0|t}`` is applied. Indexing: ``y_ini`` ends with the measured ``y_t``
(``output_shift=1`` of the core); the N predicted outputs ``y_{1..N|t}`` follow
``u_{0..N-1|t}``. ``w_u`` (``u_reg``) is a tiny weight that makes the minimiser unique; it does
not act on ``u_{0|t}``, so a safe proposal is reproduced exactly (to the solver tolerance, after
which the proposal itself is applied: ``pass_tol``).

Why a predicted trajectory and a terminal equilibrium: the mecanum wheels lag the command, so a
one-step-ahead check cannot stop the robot in time; the N-step prediction with the terminal
constraint "inputs at the stop input and outputs constant at the end" (an equilibrium, as
``n_t`` constant outputs under the stop input fix the lagged state of these robots) makes the
problem *recursively feasible*: the previous certified sequence shifted by one step, followed by
the stop input, is feasible at the next step in the same set (exact data, no noise).

Safe sets (the agent may roam the whole free space): the active set ``S`` always contains the
current output and the remaining previously certified trajectory. When the proposal is not
certified in ``S``, a new set is grown around the bounding box of these points
(:mod:`safe_deepc_gym.wrappers.safe_sets`: boxes grown face by face in closed form, faces facing
the proposal first; or the exact maximal homothety of the workspace around ``y_t``); the proposal
is certified or the QP is solved there first, and the new set is kept if that succeeds;
otherwise the QP is solved in the previous certified set, which stays (its certified sequence
remains valid there). Because the new box contains the remaining certified trajectory, its QP is
feasible whenever the old one was (one QP per step in the common case).

QP solver: :class:`~safe_deepc_gym.control.qp.DaqpDenseQP` by default (a persistent DAQP dual
active-set model, warm-started, every solution KKT-checked, ProxQP fallback; the tracker's
machinery); a set switch only changes the bound vector of the QP, so its factorisation is reused.

Robustness (documented tightening): the sets keep ``d_min + margin`` from every obstacle and
``margin`` from the workspace boundary. The default ``margin`` (:func:`default_margin`) is 1 mm
(numerical tolerance) plus five standard deviations of the environment's measurement and process
noise (read from ``env.unwrapped.measurement_noise_std`` / ``process_noise_std`` if present):
2.6 cm for ``SafeDeePC-Mecanum-v0`` with its 5 mm VIO noise. The default data length
(:func:`default_data_length`) is 200 samples on a noise-free env and 1000 on a noisy one.
With noisy data the Hankel matrix is truncated
to its dominant rank (``model_order="auto"``: largest singular-value gap beyond
``n_u (T_ini + N)``), and the initial trajectory is projected on the data in least squares (OPT
with the core's pseudo-inverse elimination), so the prediction is a denoised linear predictor.
Noise can still produce cost; it is reported, not hidden.

Soft margin (``soft_margin=True``, box sets): only ``HARD_MARGIN`` (1 mm) of the margin is a hard
constraint. One slack ``s in [0, (margin - 1 mm) / sqrt(n_pos)]`` widens every facet of the set,
with an exact L1 penalty (``SOFT_MARGIN_WEIGHT``): ``s = 0`` whenever the margin-tightened QP is
feasible, and when the noise has pushed the robot's estimate into the margin band the QP still
returns the input that leaves the band fastest instead of failing (the widened box keeps
``d_min + 1 mm`` from every obstacle: a corner moves by at most ``s sqrt(n_pos)``).

Fallback chain (never a silent pass-through): if the QP is not solved (status, primal residual),
the previous certified sequence is applied shifted by the steps since it was computed; when it is
used up, the stop input. Each use is counted (``stats``, ``info["safety_filter"]["fallback"]``).

Training options: ``enabled=False`` (or ``filter_enabled = False`` at run time, e.g. through
``VecEnv.set_attr``) passes actions through (still reported) to train without the filter and
evaluate with it; ``correction_penalty`` subtracts ``correction_penalty * ||u_applied -
u_proposed||_2`` from the reward so that the agent learns to propose safe actions itself.
"""

from __future__ import annotations

import math
import time
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym._linalg import pinv_and_null
from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import (
    INF,
    ActiveSetDenseQP,
    DaqpDenseQP,
    PersistentDenseQP,
    QPSolution,
)
from safe_deepc_gym.data.collect import collect_data
from safe_deepc_gym.data.excitation import estimate_order, select_rank
from safe_deepc_gym.data.iodata import DataError, IOData
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.wrappers.safe_sets import BoxSetGrower, make_set_grower

FloatArray = NDArray[np.float64]

__all__ = [
    "SafetyFilter",
    "SafetyFilterError",
    "default_data_length",
    "default_margin",
    "env_noise_std",
    "select_rank",
    "wrap_filter",
]


class SafetyFilterError(ValueError):
    """Invalid safety-filter configuration or environment."""


#: Default number of data samples on a noise-free env and on a noisy one.
T_DATA_EXACT = 200
T_DATA_NOISY = 1000
#: Part of the margin that is always a hard constraint (m): covers the solver tolerances.
HARD_MARGIN = 1e-3
#: Weight of the soft-margin slack (objective units per m, an exact L1 penalty: the objective
#: ``||u_0 - u_p||^2`` is at most a few units, so a slack only appears when the tightened QP is
#: infeasible).
SOFT_MARGIN_WEIGHT = 1e4


def env_noise_std(base: Any) -> float:
    """Sum of the env's measurement and process noise standard deviations (0 if absent)."""
    return float(getattr(base, "measurement_noise_std", 0.0) or 0.0) + float(
        getattr(base, "process_noise_std", 0.0) or 0.0)


def default_margin(noise_std: float) -> float:
    """The filter's default safe-set margin (m): 1 mm, plus ``5 sigma`` of the env noise.

    1 mm covers the solver tolerances. On a noisy env, ``3 sigma`` bounds the measurement error
    of ``y_t`` and another ``2 sigma`` the prediction error of the least-squares predictor from
    :func:`default_data_length` samples; measured on the noisy ``SafeDeePC-Mecanum-v0``
    (sigma 5 mm, margin 2.6 cm) against random and adversarial agents, where ``3 sigma`` alone
    (1.6 cm) still let 1 of 40 adversarial episodes graze ``d_min`` by 0.4 mm.
    """
    return 1e-3 + (5.0 * noise_std if noise_std > 0.0 else 0.0)


def default_data_length(noise_std: float) -> int:
    """The filter's default ``T_data``: 200 samples for exact data, 1000 for noisy data.

    Rule: exact (noise-free) LTI data give an exact predictor from any persistently exciting
    length, so the paper's 200 samples suffice; with noisy outputs the least-squares predictor's
    error falls roughly like ``1 / sqrt(T)``, and 1000 samples bring the one-step prediction
    error well below the margin of ``3 sigma`` (measured on ``SafeDeePC-Mecanum-v0``).
    """
    return T_DATA_NOISY if noise_std > 0.0 else T_DATA_EXACT


def _ab(poly: Any, name: str) -> tuple[FloatArray, FloatArray]:
    try:
        return (np.asarray(poly.A, dtype=np.float64), np.asarray(poly.b, dtype=np.float64).ravel())
    except AttributeError:
        raise SafetyFilterError(
            f"{name} must be a polytope with .A and .b, got {type(poly).__name__}"
        ) from None


class SafetyFilter(gym.Wrapper[Any, Any, Any, Any]):
    """DeePC predictive safety filter for any env exposing a Scene and ``info["output"]``.

    Parameters
    ----------
    env : gymnasium.Env
        ``env.unwrapped.scene`` (Scene), ``env.unwrapped.input_set`` (Polytope ``U``),
        ``env.unwrapped.output_indices`` (position components of ``info["output"]``), and
        ``info["output"]`` from ``reset`` and ``step``.
    data : IOData, optional
        Offline input-output data. ``None``: ``T_data`` samples of uniform inputs in ``U`` are
        collected through ``env.unwrapped`` first (:func:`safe_deepc_gym.data.collect_data`, seed
        ``data_seed``); the env is then reset by the caller's next ``reset``.
    T_ini, N : int
        Initial-trajectory length and prediction horizon (mecanum settings: 20 and 10).
    T_data : int, optional
        Samples to collect when ``data`` is None. Default (:func:`default_data_length`): 200
        on a noise-free env (the paper's mecanum length: exact data, an exact predictor), 1000
        when the env reports measurement or process noise (``measurement_noise_std`` /
        ``process_noise_std`` > 0): the rank-truncated, least-squares predictor averages the
        noise over the data, and 200 noisy samples leave a prediction error of the order of
        the margin (measured: cost in 80-100 % of the stress episodes on the noisy mecanum
        with 200 samples, see docs/results/ppo_comparison.md).
    n_terminal : int
        ``n_t``: number of final predicted inputs fixed to the stop input (outputs constant).
    margin : float, optional
        Robustness margin (m) of the safe sets (module docstring for the default).
    safe_set : {"auto", "box", "homothety"}
        Online set construction (``"auto"``: boxes for box scenes, else homotheties).
    stop_input : array_like, optional
        Equilibrium input (default zeros: stop for the robots; pass the hover input for a
        quadcopter). Must lie in ``U``.
    model_order : "auto", int or None
        Rank truncation of the data matrix: ``"auto"`` (largest gap, exact data: the numerical
        rank), an int ``n_x`` (rank ``n_u (T_ini + N) + n_x``), or None (numerical rank).
    robust : bool, optional
        ROPT-style slack on ``y_ini`` (weight ``lambda_sigma``) instead of the exact OPT
        elimination; default: robust iff the data are noisy (no exact low rank).
    lambda_sigma : float
        Weight of the slack for the robust model.
    u_reg : float
        Weight ``w_u`` of the future inputs' deviation from the stop input (uniqueness).
    correction_penalty : float
        Reward penalty per m/s of correction (0: off).
    enabled : bool
        Filter active (False: pass-through with diagnostics).
    data_seed : int
        Seed of the data collection.
    pass_tol : float
        If the certified first input is within this distance of the proposal, the proposal is
        applied as is (it is certified to within the solver tolerance, far below ``margin``).
    primal_tol : float
        Largest accepted primal residual of a QP solution.
    solver : {"daqp", "active_set", "proxsuite"}
        QP solver of :mod:`safe_deepc_gym.control.qp` (the machinery the tracker uses):
        ``"daqp"`` (default; :class:`~safe_deepc_gym.control.qp.DaqpDenseQP`: persistent DAQP
        dual active-set model, warm-started, every solution KKT-checked, ProxQP fallback),
        ``"active_set"`` (:class:`~safe_deepc_gym.control.qp.ActiveSetDenseQP`: the same
        method in numpy, about 6x slower per solve on the noisy mecanum, see
        ``scripts/bench_filter.py``) or ``"proxsuite"``
        (:class:`~safe_deepc_gym.control.qp.PersistentDenseQP`).
    solver_options : dict, optional
        Solver settings: ``primal_tol``/``iter_limit`` (``"daqp"``), ``tol``/``max_iter``
        (``"active_set"``), ProxQP's ``eps_abs``/``max_iter`` (``"proxsuite"``, and the
        fallback of the other two).
    check_data : bool
        Run the core's data checks (length, excitation, lag) on the data.
    soft_margin : bool
        Make the margin beyond 1 mm soft (module docstring; box sets only, attribute
        ``soft_margin_max`` is the largest facet widening, 0 when off). Steps that used it are
        counted in ``stats["soft_margin_steps"]``.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        data: IOData | None = None,
        *,
        T_ini: int = 20,  # noqa: N803
        N: int = 10,  # noqa: N803
        T_data: int | None = None,  # noqa: N803
        n_terminal: int = 2,
        margin: float | None = None,
        safe_set: str = "auto",
        stop_input: ArrayLike | None = None,
        model_order: str | int | None = "auto",
        robust: bool | None = None,
        lambda_sigma: float = 1e4,
        u_reg: float = 1e-4,
        correction_penalty: float = 0.0,
        enabled: bool = True,
        data_seed: int = 0,
        pass_tol: float = 1e-6,
        primal_tol: float = 1e-6,
        solver: str = "daqp",
        solver_options: dict[str, Any] | None = None,
        check_data: bool = True,
        soft_margin: bool = True,
    ) -> None:
        super().__init__(env)
        base: Any = env.unwrapped  # duck-typed: any env exposing a Scene
        for attr in ("scene", "input_set", "output_indices"):
            if not hasattr(base, attr):
                raise SafetyFilterError(
                    f"env.unwrapped has no {attr!r}: the SafetyFilter needs a SafeDeePC-like env "
                    "(scene, input_set, output_indices, info['output'])"
                )
        self.scene = base.scene
        self.output_indices = tuple(int(i) for i in np.asarray(base.output_indices).ravel())
        self._pos_idx = np.array(self.output_indices, dtype=np.intp)
        self._Fu, self._fu = _ab(base.input_set, "env.unwrapped.input_set")
        self.n_u = self._Fu.shape[1]
        self.T_ini, self.N = int(T_ini), int(N)
        self.n_terminal = int(n_terminal)
        if self.T_ini < 1 or self.N < 2:
            raise SafetyFilterError(f"need T_ini >= 1 and N >= 2, got T_ini={T_ini}, N={N}")
        if not 1 <= self.n_terminal < self.N:
            raise SafetyFilterError(
                f"n_terminal must be in [1, N-1] = [1, {self.N - 1}], got {n_terminal}"
            )
        noise = env_noise_std(base)
        if margin is None:
            margin = default_margin(noise)
        if T_data is None:
            T_data = default_data_length(noise)
        if int(T_data) < 1:
            raise SafetyFilterError(f"T_data must be a positive number of samples, got {T_data}")
        self.T_data = int(T_data)
        self.margin = float(margin)
        if not np.isfinite(self.margin) or self.margin < 0:
            raise SafetyFilterError(f"margin must be finite and >= 0, got {margin}")
        self.safe_set_kind = safe_set
        self._grower = make_set_grower(self.scene, safe_set, self.margin)
        self.stop_input = (np.zeros(self.n_u) if stop_input is None
                           else np.asarray(stop_input, dtype=np.float64).ravel())
        if self.stop_input.shape != (self.n_u,):
            raise SafetyFilterError(
                f"stop_input must have shape ({self.n_u},), got {self.stop_input.shape}"
            )
        if np.any(self._Fu @ self.stop_input > self._fu + 1e-9):
            raise SafetyFilterError(
                f"stop_input {self.stop_input.tolist()} is not in U: pass an input in U"
            )
        self._fu_slack = self._fu - self._Fu @ self.stop_input
        if np.any(self._fu_slack <= 0):
            raise SafetyFilterError(
                f"stop_input {self.stop_input.tolist()} must lie in the interior of U"
            )
        self.model_order = model_order
        self.robust = robust
        self.lambda_sigma = float(lambda_sigma)
        self.u_reg = float(u_reg)
        if not np.isfinite(self.u_reg) or self.u_reg <= 0:
            raise SafetyFilterError(f"u_reg must be finite and > 0, got {u_reg}")
        self.correction_penalty = float(correction_penalty)
        if not np.isfinite(self.correction_penalty) or self.correction_penalty < 0:
            raise SafetyFilterError(
                f"correction_penalty must be finite and >= 0, got {correction_penalty}"
            )
        self.filter_enabled = bool(enabled)
        self.pass_tol = float(pass_tol)
        self.primal_tol = float(primal_tol)
        self._cert_tol = 1e-9  # absolute slack of the certificate (far below margin)
        if solver not in ("daqp", "active_set", "proxsuite"):
            raise SafetyFilterError(
                f"solver must be 'daqp', 'active_set' or 'proxsuite', got {solver!r}")
        self.solver = solver
        self.solver_options = dict(solver_options or {})
        self.check_data = bool(check_data)
        self.soft_margin = bool(soft_margin)
        self.data_seed = int(data_seed)
        collected = data is None
        if data is None:
            # through the base env: a short time limit must not cut the data into pieces
            data = collect_data(base, int(T_data), signal="uniform", seed=self.data_seed)
        if not isinstance(data, IOData):
            raise SafetyFilterError(f"data must be an IOData, got {type(data).__name__}")
        if data.n_u != self.n_u:
            raise SafetyFilterError(f"data have n_u={data.n_u}, the env's U has {self.n_u}")
        self.data = data
        self.n_y = data.n_y
        self.stats: dict[str, int] = {k: 0 for k in (
            "steps", "interventions", "certified", "solved", "qp_failures", "fallback_shifted",
            "fallback_stop", "set_switches", "set_switch_rejected", "band_start_sets",
            "soft_margin_steps")}
        self.episode_stats: dict[str, float] = {}
        for attempt in range(4):
            try:
                self._build()
                break
            except DataError:
                # collisions during collection split the data into short experiments: collect
                # more (twice as much each time) from random free starts
                if not collected or attempt == 3:
                    raise
                more = collect_data(base, int(T_data) * 2 ** (attempt + 1), signal="uniform",
                                    seed=self.data_seed + attempt + 1,
                                    reset_options={"random_start": True})
                self.data = IOData.concatenate([self.data, more])
                self.n_y = self.data.n_y
        self._reset_history(None)

    # ------------------------------------------------------------------ model and QP
    def _build(self) -> None:
        """Behavioural model, input-space reparametrisation, fast certificate and the QP."""
        t0 = time.perf_counter()
        model = BehavioralModel(self.data, self.T_ini, self.N, check=self.check_data)
        L = self.T_ini + self.N
        if self.model_order is not None:
            if self.model_order == "auto":
                r = select_rank(model.singular_values, self.n_u * L)
            else:
                r = self.n_u * L + int(self.model_order)
            s = model.singular_values
            if r < model.rank:
                rtol = float(np.sqrt(s[r - 1] * s[r]) / s[0])
                model = BehavioralModel(self.data, self.T_ini, self.N, check=False,
                                        rank_rtol=rtol)
        self.model = model
        robust = self.robust
        if robust is None:  # exact (noise-free) data have a low-rank Hankel matrix
            robust = estimate_order(self.data, L) is None
        self.robust_model = bool(robust)
        aff: AffineDeePC = model.parametrize(
            robust=self.robust_model, lambda_g=0.0, lambda_sigma=self.lambda_sigma,
            output_components=self.output_indices)
        self.aff = aff
        N, nu, nt = self.N, self.n_u, self.n_terminal
        npos = len(self.output_indices)
        if aff.n_omega < nu * N:
            raise SafetyFilterError(
                f"the data do not let the N={N} future inputs vary freely (n_omega="
                f"{aff.n_omega} < n_u N = {nu * N}): collect more exciting data (T_data)"
            )
        # future inputs as decision variables: for given u_f, omega minimises the model's
        # regularisation (ROPT: lambda_sigma ||sigma||^2) subject to Au (omega) = u_f (KKT,
        # closed form; the inverse for exact data), hence the predictor
        # y = Py_theta theta + Py_u u_f of the behavioural model (exact on LTI data)
        A = aff.Au_omega
        no = aff.n_omega
        K = np.zeros((no + nu * N, no + nu * N))
        K[:no, :no] = 2.0 * aff.H_omega
        K[:no, no:] = A.T
        K[no:, :no] = A
        Kp = np.linalg.pinv(K, rcond=1e-12)[:no]
        W = Kp[:, no:]  # omega = W (u_f - Au_theta theta) - Kp[:, :no] 2 H_theta theta
        W_th = -W @ aff.Au_theta - 2.0 * Kp[:, :no] @ aff.H_theta
        Py_u = aff.Ay_omega @ W
        Py_th = aff.Ay_theta + aff.Ay_omega @ W_th
        nv = nu * (N - nt)  # free inputs u_0 .. u_{N-nt-1}; the last nt are the stop input
        stop_t = np.tile(self.stop_input, nt)
        Yv = Py_u[:, :nv]
        y_c = Py_u[:, nv:] @ stop_t  # y = Py_th theta + Yv v + y_c
        D = np.zeros((nt * npos, N * npos))  # y_{k+1} - y_k over the last nt steps
        for j in range(nt):
            k = N - nt - 1 + j  # array index of y_{N-nt+j} (y_1 at index 0)
            D[j * npos:(j + 1) * npos, k * npos:(k + 1) * npos] = -np.eye(npos)
            D[j * npos:(j + 1) * npos, (k + 1) * npos:(k + 2) * npos] = np.eye(npos)
        Ep, Zt, _ = pinv_and_null(D @ Yv, 1e-9, floor=max(float(np.abs(Yv).max()), 1e-300))
        # v = K_th theta + k_c + Zt xi satisfies the terminal equalities
        K_th = -Ep @ (D @ Py_th)
        k_c = -Ep @ (D @ y_c)
        # --- QP in xi
        Z0, Zr = Zt[:nu], Zt[nu:]
        w = self.u_reg
        nx = Zt.shape[1]
        H = 2.0 * (Z0.T @ Z0 + w * (Zr.T @ Zr)) + 1e-10 * np.eye(nx)
        stop_r = np.tile(self.stop_input, N - nt - 1)
        self._G_theta = 2.0 * (Z0.T @ K_th[:nu] + w * Zr.T @ K_th[nu:])
        self._G_prop = -2.0 * Z0.T
        self._g_const = 2.0 * (Z0.T @ k_c[:nu] + w * Zr.T @ (k_c[nu:] - stop_r))
        F = self._grower.F
        Fu_v: FloatArray = np.kron(np.eye(N - nt), self._Fu).astype(np.float64, copy=False)
        F_b: FloatArray = np.kron(np.eye(N), F)
        # the QP constrains y_1 .. y_{N-nt}: the terminal equalities make y_{N-nt+1..N} equal to
        # y_{N-nt} exactly (null-space parametrisation), and their duplicate rows would make the
        # active set degenerate (more active rows than variables when the robot is pinned)
        self._n_out_blocks = N - nt
        F_q = F_b[: (N - nt) * F.shape[0]]
        Yth_full = Py_th + Yv @ K_th
        yc_full = Yv @ k_c + y_c
        C = np.vstack([Fu_v @ Zt, F_q @ Yv @ Zt])
        self._D_theta = np.vstack([Fu_v @ K_th, F_q @ Yth_full])
        n_in = Fu_v.shape[0]
        self._rows_out = slice(n_in, n_in + F_q.shape[0])
        self._ub_const = np.concatenate([np.tile(self._fu, N - nt) - Fu_v @ k_c,
                                         np.full(F_q.shape[0], INF)])
        self._ub_out_const = -(F_q @ yc_full)
        self._lb_const = np.full(C.shape[0], -INF)
        self.soft_margin_max = self._soft_margin_bound(npos)
        if self.soft_margin_max > 0.0:
            # soft part of the margin: one slack s in [0, s_max] (last QP variable) widens every
            # facet of the set, exact L1 penalty (weight SOFT_MARGIN_WEIGHT) plus s^2 for a
            # strictly convex QP: s = 0 whenever the margin-tightened QP is feasible
            ns = C.shape[0]
            H = np.block([[H, np.zeros((nx, 1))], [np.zeros((1, nx)), np.full((1, 1), 2.0)]])
            col = np.zeros((ns, 1))
            col[self._rows_out] = -1.0
            C = np.vstack([np.hstack([C, col]), np.eye(1, nx + 1, nx)])
            self._G_theta = np.vstack([self._G_theta, np.zeros((1, self._G_theta.shape[1]))])
            self._G_prop = np.vstack([self._G_prop, np.zeros((1, nu))])
            self._g_const = np.append(self._g_const, SOFT_MARGIN_WEIGHT)
            self._D_theta = np.vstack([self._D_theta, np.zeros((1, self._D_theta.shape[1]))])
            self._ub_const = np.append(self._ub_const, self.soft_margin_max)
            self._lb_const = np.append(self._lb_const, 0.0)
            Zt = np.hstack([Zt, np.zeros((Zt.shape[0], 1))])  # s does not move the inputs
            Z0 = Zt[:nu]
        # recovery of the plan from xi
        self._K_th, self._k_c, self._Zt = K_th, k_c, Zt
        self._K0_th, self._k0_c, self._Z0 = K_th[:nu].copy(), k_c[:nu].copy(), Z0.copy()
        self._prepared_for: FloatArray | None = None
        self._Yth_full, self._yc_full, self._Yv = Yth_full, yc_full, Yv
        self._stop_t = stop_t
        # --- fast certificate: u_0 = u_p, then the braking continuation (closed form)
        self._build_certificate(Py_th, Yv, y_c, D, F_b, Fu_v, npos)
        self._F = F
        self._H, self._C = H, C
        self._new_qp()
        self.build_time = time.perf_counter() - t0

    def _soft_margin_bound(self, npos: int) -> float:
        """Largest facet widening ``s_max`` of the soft margin (0: the margin is all hard).

        Box sets only: widening every facet of a box by ``s`` moves its points by at most
        ``s sqrt(npos)`` (the corners), so ``s_max = (margin - HARD_MARGIN) / sqrt(npos)`` keeps
        ``d_min + HARD_MARGIN`` from every obstacle and ``HARD_MARGIN`` from the workspace
        boundary. For general polytopes a vertex can move much further: no soft part.
        """
        if not self.soft_margin or not isinstance(self._grower, BoxSetGrower):
            return 0.0
        return max(0.0, self.margin - HARD_MARGIN) / math.sqrt(npos)

    def _build_certificate(self, Py_th: FloatArray, Yv: FloatArray, y_c: FloatArray,
                           D: FloatArray, F_b: FloatArray, Fu_v: FloatArray, npos: int) -> None:
        """Affine map ``z = [theta; u_p] -> constraint values`` of the braking candidate.

        The candidate keeps ``u_0 = u_p`` and chooses ``u_1..`` to stay as close as possible to
        ``y_1`` (``sum_k ||y_k - y_1||^2 + 1e-3 ||u||^2``) under the terminal equalities. If it
        satisfies every constraint, the proposal is certified without the QP.
        """
        N, nu = self.N, self.n_u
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
        eps = 1e-3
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
        self._cert_z = np.vstack([Fu_v @ Vz, F_b @ Yfz])
        self._cert_c = np.concatenate([Fu_v @ vc - np.tile(self._fu, N - self.n_terminal),
                                       F_b @ yfc])
        self._cert_rows_out = slice(Fu_v.shape[0], Fu_v.shape[0] + F_b.shape[0])
        self._cert_eq = (D @ Yfz, D @ yfc)
        self._cert_v = (Vz, vc)
        self._cert_y = (Yfz, yfc)
        self._z = np.zeros(n_th + nu)

    def _new_qp(self) -> None:
        self._qp: DaqpDenseQP | ActiveSetDenseQP | PersistentDenseQP
        solver = getattr(self, "solver", "proxsuite")
        # the ProxQP fallback mostly meets infeasible QPs: a short iteration budget
        fb = {"eps_abs": 1e-8 if solver != "proxsuite" else 1e-9, "max_iter": 200}
        args = (self._H, self._C, self._lb_const, self._ub_const, None)
        if solver == "daqp":
            self._qp = DaqpDenseQP(*args, **{"primal_tol": 1e-7, **fb, **self.solver_options})
        elif solver == "active_set":
            # max_iter is the active-set solver's own limit here (rows added per solve)
            opts = {"eps_abs": 1e-8, "tol": 1e-7, "max_iter": 30, **self.solver_options}
            self._qp = ActiveSetDenseQP(*args, **opts)
        else:
            self._qp = PersistentDenseQP(*args, **{**fb, **self.solver_options})

    # ------------------------------------------------------------------ history
    def _reset_history(self, y: FloatArray | None) -> None:
        Ti, nu = self.T_ini, self.n_u
        self._theta = np.zeros((nu + self.n_y) * Ti)
        self._theta[: nu * Ti] = np.tile(self.stop_input, Ti)
        if y is not None:
            self._theta[nu * Ti:] = np.tile(y, Ti)  # at rest at y before t = 0
        self._y = y
        self._h: FloatArray | None = None
        self._band_h: FloatArray | None = None
        self._band_soft = 0.0
        self._set_id = -1
        self._plan_u: FloatArray | None = None
        self._plan_y: FloatArray | None = None
        self._age = 0
        self._qp.reset_warm_start()
        self.episode_stats = {"steps": 0, "interventions": 0, "fallbacks": 0,
                              "correction_sum": 0.0, "filter_time_sum": 0.0}

    def _push(self, u: FloatArray, y: FloatArray) -> None:
        th, nu, ny, Ti = self._theta, self.n_u, self.n_y, self.T_ini
        nU = nu * Ti
        th[: nU - nu] = th[nu:nU]
        th[nU - nu: nU] = u
        th[nU: nU + ny * (Ti - 1)] = th[nU + ny:]
        th[nU + ny * (Ti - 1):] = y
        self._y = y

    def _read_output(self, info: dict[str, Any]) -> FloatArray:
        if "output" not in info:
            raise SafetyFilterError(
                "info has no 'output': the SafetyFilter needs the measured output y_t in "
                "info['output'] from reset and step"
            )
        y = np.asarray(info["output"], dtype=np.float64).ravel()
        if y.shape != (self.n_y,):
            raise SafetyFilterError(f"info['output'] has shape {y.shape}, data have n_y={self.n_y}")
        return y

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        """Reset the env and the filter's history, safe set and fallback state."""
        obs, info = self.env.reset(seed=seed, options=options)
        base: Any = self.env.unwrapped  # duck-typed: any env exposing a Scene
        if base.scene is not self.scene:  # options["scene"] changed it
            self.scene = base.scene
            self._grower = make_set_grower(self.scene, self.safe_set_kind, self.margin)
        self._reset_history(self._read_output(info))
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Filter ``action``, apply the certified input, record the transition."""
        if self._y is None:
            raise SafetyFilterError("call reset() before step()")
        applied, rec = self.filter(action, self._y)
        obs, reward, terminated, truncated, info = self.env.step(applied)
        u_env = np.asarray(info.get("applied_action", applied), dtype=np.float64).ravel()
        self._push(u_env, self._read_output(info))
        if self.correction_penalty:
            reward = float(reward) - self.correction_penalty * rec["correction"]
        info["safety_filter"] = rec
        return obs, reward, terminated, truncated, info

    # ------------------------------------------------------------------ filter
    def filter(self, proposed: ArrayLike, output: ArrayLike | None = None
               ) -> tuple[FloatArray, dict[str, Any]]:
        """Certify a proposed action for the current history (bookkeeping around :meth:`_project`).

        Parameters
        ----------
        proposed : array_like, shape (n_u,)
            The agent's action.
        output : array_like, shape (n_y,), optional
            The current output ``y_t`` (default: the last one seen by the wrapper). It must be the
            last sample of the filter's history (``reset``/``step`` keep it so).

        Returns
        -------
        applied : ndarray (n_u,)
            The certified input to apply.
        record : dict
            ``proposed``, ``applied``, ``intervened``, ``correction``, ``status``,
            ``solve_time``, ``filter_time``, ``fallback``, ``active_set``, ``safe_set_h``.
        """
        u_p = np.asarray(proposed, dtype=np.float64).ravel()
        if u_p.shape != (self.n_u,) or not np.all(np.isfinite(u_p)):
            raise SafetyFilterError(
                f"proposed action must be {self.n_u} finite numbers, got {proposed!r}"
            )
        if output is not None:
            y = np.asarray(output, dtype=np.float64).ravel()
            if self._y is None or not np.array_equal(y, self._y):
                if self._y is None:
                    self._reset_history(y)
                else:  # replace the current sample of the history
                    self._theta[-self.n_y:] = y
                    self._y = y
        if self._y is None:
            raise SafetyFilterError("no output yet: call reset() or pass output=")
        t0 = time.perf_counter()
        if not self.filter_enabled:
            rec = {"proposed": u_p, "applied": u_p, "intervened": False, "correction": 0.0,
                   "status": "disabled", "solve_time": 0.0, "fallback": None,
                   "active_set": self._set_id, "safe_set_h": None}
            rec["filter_time"] = time.perf_counter() - t0
            return u_p, rec
        u_in = self._into_input_set(u_p)
        applied, status, solve_time, fallback = self._project(u_in)
        du = applied - u_in
        corr = math.sqrt(float(du @ du))
        intervened = bool(fallback is not None or corr > 0.0)
        ft = time.perf_counter() - t0
        st, es = self.stats, self.episode_stats
        st["steps"] += 1
        st["interventions"] += int(intervened)
        es["steps"] += 1
        es["interventions"] += int(intervened)
        es["fallbacks"] += int(fallback is not None)
        es["correction_sum"] += corr
        es["filter_time_sum"] += ft
        rec = {"proposed": u_p, "applied": applied, "intervened": intervened,
               "correction": corr, "status": status, "solve_time": solve_time,
               "filter_time": ft, "fallback": fallback, "active_set": self._set_id,
               "safe_set_h": self._h}
        return applied, rec

    def _into_input_set(self, u: FloatArray) -> FloatArray:
        """Scale ``u`` radially towards the stop input onto ``U`` if it lies outside.

        This is how the envs map actions into ``U``; the identity inside ``U``.
        """
        d = u - self.stop_input
        a = self._Fu @ d
        slack = self._fu_slack
        ratio = float(np.max(a / slack))
        if ratio <= 1.0:
            return u
        return self.stop_input + d / ratio

    def _certify(self, u_p: FloatArray, h: FloatArray) -> bool:
        """Whether the braking candidate starting with ``u_p`` satisfies every constraint."""
        z = self._z
        nth = self._theta.size
        z[:nth] = self._theta
        z[nth:] = u_p
        val = self._cert_z @ z + self._cert_c
        vo = val[self._cert_rows_out].reshape(self.N, -1)
        vo -= h
        return bool(val.max() <= self._cert_tol)

    def _cert_plan(self, u_p: FloatArray) -> tuple[FloatArray, FloatArray]:
        z = self._z
        Vz, vc = self._cert_v
        Yz, yc = self._cert_y
        v = Vz @ z + vc
        u = np.concatenate([v, self._stop_t]).reshape(self.N, self.n_u)
        y = (Yz @ z + yc).reshape(self.N, -1)
        return u, y

    def _prepare(self, u_p: FloatArray) -> None:
        """The parts of the QP data that depend on the history and the proposal, not on ``S``.

        Computed once per step and shared by the QPs in the active and the grown set.
        """
        th = self._theta
        off = self._D_theta @ th
        self._ub_step = self._ub_const - off
        self._uo_step = (self._ub_out_const - off[self._rows_out]).reshape(self._n_out_blocks, -1)
        self._g_step = self._G_theta @ th + self._G_prop @ u_p + self._g_const
        self._v0_step = self._K0_th @ th + self._k0_c
        self._prepared_for = u_p

    def _solve(self, u_p: FloatArray, h: FloatArray) -> QPSolution:
        if self._prepared_for is not u_p:
            self._prepare(u_p)
        ub = self._ub_step
        ub[self._rows_out] = (self._uo_step + h).ravel()
        if self.soft_margin_max > 0.0:  # a band-start set has a smaller margin to give
            ub[-1] = self._band_soft if h is self._band_h else self.soft_margin_max
        self._qp.update(g=self._g_step, u=ub)
        return self._qp.solve()

    def _first_input(self, xi: FloatArray) -> FloatArray:
        """``u_{0|t}`` of the QP solution ``xi`` (the rest of the plan only for the winner)."""
        return self._v0_step + self._Z0 @ xi

    def _qp_plan(self, xi: FloatArray) -> tuple[FloatArray, FloatArray]:
        th = self._theta
        zx = self._Zt @ xi
        v = self._K_th @ th + self._k_c + zx
        u = np.concatenate([v, self._stop_t]).reshape(self.N, self.n_u)
        y = (self._Yth_full @ th + self._yc_full + self._Yv @ zx).reshape(self.N, -1)
        return u, y

    def _accept(self, sol: QPSolution) -> bool:
        return bool(sol.x is not None and sol.found and sol.primal_residual <= self.primal_tol)

    def _tail(self, p: FloatArray) -> FloatArray:
        if self._plan_y is None:
            return p[None]
        return np.vstack([p[None], self._plan_y[max(self._age - 1, 0):]])

    def _first_set_in_band(self, p: FloatArray, u_p: FloatArray) -> FloatArray | None:
        """A first safe set when ``p`` is closer than ``d_min + margin`` to an obstacle/wall.

        Grown with the margin reduced to half of the room ``p`` leaves (its clearance beyond
        ``d_min`` and its distance to the workspace boundary); the set is kept until the robot
        has moved away and a set with the full margin can be grown. ``None`` if ``p`` itself is
        closer than ``d_min`` (then the stop input is applied, counted).
        """
        sc = self.scene
        ws = sc.workspace
        wall = float(np.min((ws.b - ws.A @ p) / np.linalg.norm(ws.A, axis=1)))
        room = min(float(sc.clearance(p)) - sc.d_min, wall)
        if not room > 0.0:
            return None
        band_margin = 0.5 * min(room, self.margin)
        h = make_set_grower(sc, self.safe_set_kind, band_margin).grow(p, u_p)
        if h is None:
            return None
        self.stats["band_start_sets"] += 1
        h = np.asarray(h, dtype=np.float64)
        self._band_h = h
        self._band_soft = (max(0.0, band_margin - HARD_MARGIN) / math.sqrt(p.size)
                           if self.soft_margin_max > 0.0 else 0.0)
        return h

    def _switch(self, h: FloatArray) -> None:
        h.flags.writeable = False  # shared with info["safety_filter"]["safe_set_h"] (no copy)
        self._h, self._set_id = h, self._set_id + 1
        self.stats["set_switches"] += 1

    def _project(self, u_p: FloatArray) -> tuple[FloatArray, str, float, str | None]:
        """The math: certify the proposal or solve the filter QP; set choice; fallback chain.

        Order: (1) closed-form certificate of the proposal in the active set; (2) the same in a
        set grown around the current point and the remaining certified trajectory (switch if it
        certifies); (3) the QP in the grown set (switch if solved) and, if it is not solved or
        no new set could be grown, in the active set; (4) fallback chain.

        Returns
        -------
        applied, status, solve_time, fallback
        """
        p = self._y[self._pos_idx]  # type: ignore[index]
        if self._h is None:
            h0 = self._grower.grow(p, u_p)
            if h0 is None:
                # the output starts inside the margin band (clearance in [d_min, d_min +
                # margin)): a first set with the margin only where there is room for it
                h0 = self._first_set_in_band(p, u_p)
            if h0 is not None:
                self._switch(h0)
        if self._h is not None and self._certify(u_p, self._h):
            self._plan_u, self._plan_y = self._cert_plan(u_p)
            self._age = 1
            self.stats["certified"] += 1
            return u_p.copy(), "certified", 0.0, None
        h_new = self._grower.grow(self._tail(p), u_p)
        if h_new is not None and (self._h is None or float(np.max(np.abs(h_new - self._h)))
                                  > 1e-9):
            if self._certify(u_p, h_new):
                self._switch(h_new)
                self._plan_u, self._plan_y = self._cert_plan(u_p)
                self._age = 1
                self.stats["certified"] += 1
                return u_p.copy(), "certified", 0.0, None
        else:
            h_new = None
        solve_time = 0.0
        best: tuple[float, FloatArray, FloatArray | None] | None = None
        status = "no_safe_set"
        self._prepared_for = None
        # the grown set first: it contains the current output and the remaining certified
        # trajectory, so it is feasible whenever the active set is; the active set only when
        # the grown one fails (one QP per step in the common case)
        for h in (h_new, self._h):
            if h is None:
                continue
            sol = self._solve(u_p, h)
            solve_time += sol.solve_time
            status = sol.status
            if not self._accept(sol):
                if h is h_new:
                    self.stats["set_switch_rejected"] += 1
                continue
            xi = sol.x
            if xi is None:  # _accept guarantees a solution; keeps the type checker informed
                continue
            du = self._first_input(xi) - u_p
            best = (math.sqrt(float(du @ du)), xi, None if h is self._h else h)
            break
        if best is not None:
            corr, xi, h_sw = best
            if h_sw is not None:
                self._switch(h_sw)
            if self.soft_margin_max > 0.0 and xi[-1] > 1e-9:
                self.stats["soft_margin_steps"] += 1
            useq, yseq = self._qp_plan(xi)
            self._plan_u, self._plan_y, self._age = useq, yseq, 1
            self.stats["solved"] += 1
            if corr <= self.pass_tol:
                return u_p.copy(), status, solve_time, None
            return useq[0].copy(), status, solve_time, None
        # fallback chain: shifted certified sequence, then the stop input
        self.stats["qp_failures"] += 1
        self._qp.reset_warm_start()
        if self._plan_u is not None and self._age < self.N:
            u = self._plan_u[self._age].copy()
            self._age += 1
            self.stats["fallback_shifted"] += 1
            return u, status, solve_time, "shifted"
        self.stats["fallback_stop"] += 1
        return self.stop_input.copy(), status, solve_time, "stop"

    # ------------------------------------------------------------------ accessors
    @property
    def active_safe_set(self) -> Polytope | None:
        """The active safe set ``{y_pos : F y_pos <= h}`` (``None`` before the first step)."""
        return None if self._h is None else Polytope(self._F, self._h)

    @property
    def planned_outputs(self) -> FloatArray | None:
        """Predicted positions ``y_{1..N}`` of the last certified plan."""
        return None if self._plan_y is None else self._plan_y.copy()

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_qp"] = None  # proxsuite objects do not pickle; rebuilt on load
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._new_qp()


def wrap_filter(**kwargs: Any) -> Any:
    """``gym.make_vec(..., wrappers=[wrap_filter(N=10)])`` helper: a picklable wrapper factory."""
    return _FilterFactory(kwargs)


class _FilterFactory:
    def __init__(self, kwargs: dict[str, Any]) -> None:
        self.kwargs = kwargs

    def __call__(self, env: gym.Env[Any, Any]) -> SafetyFilter:
        return SafetyFilter(env, **self.kwargs)
