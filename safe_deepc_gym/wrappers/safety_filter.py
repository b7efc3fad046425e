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
current output and the remaining previously certified trajectory. When the QP would change the
proposal (or fails), a new set is grown around the bounding box of these points
(:mod:`safe_deepc_gym.wrappers.safe_sets`: boxes grown face by face in closed form, faces facing
the proposal first; or the exact maximal homothety of the workspace around ``y_t``) and the QP is
re-solved there. The new set is kept only if its QP is solved and the correction is not larger;
otherwise the previous certified set stays (its certified sequence remains valid there). Because
the new box contains the remaining certified trajectory, its QP is feasible whenever the old one
was.

Robustness (documented tightening): the sets keep ``d_min + margin`` from every obstacle and
``margin`` from the workspace boundary. The default ``margin`` is 1 mm (numerical tolerance) plus
three standard deviations of the environment's measurement and process noise (read from
``env.unwrapped.measurement_noise_std`` / ``process_noise_std`` if present): about 1.6 cm for
``SafeDeePC-Mecanum-v0`` with its 5 mm VIO noise. With noisy data the Hankel matrix is truncated
to its dominant rank (``model_order="auto"``: largest singular-value gap beyond
``n_u (T_ini + N)``), and the initial trajectory is projected on the data in least squares (OPT
with the core's pseudo-inverse elimination), so the prediction is a denoised linear predictor.
Noise can still produce cost; it is reported, not hidden.

Fallback chain (never a silent pass-through): if the QP is not solved (status, primal residual),
the previous certified sequence is applied shifted by the steps since it was computed; when it is
used up, the stop input. Each use is counted (``stats``, ``info["safety_filter"]["fallback"]``).

Training options: ``enabled=False`` (or ``filter_enabled = False`` at run time, e.g. through
``VecEnv.set_attr``) passes actions through (still reported) to train without the filter and
evaluate with it; ``correction_penalty`` subtracts ``correction_penalty * ||u_applied -
u_proposed||_2`` from the reward so that the agent learns to propose safe actions itself.
"""

from __future__ import annotations

import time
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import INF, PersistentDenseQP, QPSolution
from safe_deepc_gym.data.collect import collect_data
from safe_deepc_gym.data.iodata import IOData
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.wrappers.safe_sets import make_set_grower

FloatArray = NDArray[np.float64]

__all__ = ["SafetyFilter", "SafetyFilterError", "select_rank", "wrap_filter"]


class SafetyFilterError(ValueError):
    """Invalid safety-filter configuration or environment."""


def select_rank(singular_values: ArrayLike, min_rank: int, min_gap: float = 10.0) -> int:
    """Rank at the largest singular-value gap at or after ``min_rank`` (low-rank denoising).

    Parameters
    ----------
    singular_values : array_like
        Descending singular values.
    min_rank : int
        Smallest admissible rank (``n_u (T_ini + N)`` for a behavioural model).
    min_gap : float
        The gap ratio ``s[r-1] / s[r]`` must exceed this, else the full length is returned.

    Returns
    -------
    int
    """
    s = np.asarray(singular_values, dtype=np.float64)
    n = s.size
    if n <= min_rank + 1:
        return n
    tiny = max(s[0], 1.0) * 1e-300
    ratios = s[min_rank - 1 : n - 1] / np.maximum(s[min_rank:], tiny)
    j = int(np.argmax(ratios))
    return min_rank + j if ratios[j] >= min_gap else n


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
        collected through ``env`` first (:func:`safe_deepc_gym.data.collect_data`, seed
        ``data_seed``); the env is then reset by the caller's next ``reset``.
    T_ini, N : int
        Initial-trajectory length and prediction horizon (mecanum settings: 20 and 10).
    T_data : int, optional
        Samples to collect when ``data`` is None (default 200).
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
    u_reg : float
        Weight ``w_u`` of the future inputs' deviation from the stop input (uniqueness).
    lambda_g : float
        Weight of ``||g||^2`` (0: exact behavioural model on the chosen rank).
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
    solver_options : dict, optional
        ProxQP settings (``eps_abs``, ``max_iter``).
    check_data : bool
        Run the core's data checks (length, excitation, lag) on the data.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        data: IOData | None = None,
        *,
        T_ini: int = 20,  # noqa: N803
        N: int = 10,  # noqa: N803
        T_data: int = 200,  # noqa: N803
        n_terminal: int = 2,
        margin: float | None = None,
        safe_set: str = "auto",
        stop_input: ArrayLike | None = None,
        model_order: str | int | None = "auto",
        u_reg: float = 1e-4,
        lambda_g: float = 0.0,
        correction_penalty: float = 0.0,
        enabled: bool = True,
        data_seed: int = 0,
        pass_tol: float = 1e-6,
        primal_tol: float = 1e-6,
        solver_options: dict[str, Any] | None = None,
        check_data: bool = True,
    ) -> None:
        super().__init__(env)
        base = env.unwrapped
        for attr in ("scene", "input_set", "output_indices"):
            if not hasattr(base, attr):
                raise SafetyFilterError(
                    f"env.unwrapped has no {attr!r}: the SafetyFilter needs a SafeDeePC-like env "
                    "(scene, input_set, output_indices, info['output'])"
                )
        self.scene = base.scene
        self.output_indices = tuple(int(i) for i in np.asarray(base.output_indices).ravel())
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
        if margin is None:
            noise = float(getattr(base, "measurement_noise_std", 0.0) or 0.0) + float(
                getattr(base, "process_noise_std", 0.0) or 0.0
            )
            margin = 1e-3 + 3.0 * noise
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
        self.model_order = model_order
        self.u_reg = float(u_reg)
        self.lambda_g = float(lambda_g)
        if self.u_reg < 0 or self.lambda_g < 0:
            raise SafetyFilterError(f"u_reg and lambda_g must be >= 0, got {u_reg}, {lambda_g}")
        self.correction_penalty = float(correction_penalty)
        if not np.isfinite(self.correction_penalty) or self.correction_penalty < 0:
            raise SafetyFilterError(
                f"correction_penalty must be finite and >= 0, got {correction_penalty}"
            )
        self.filter_enabled = bool(enabled)
        self.pass_tol = float(pass_tol)
        self.primal_tol = float(primal_tol)
        self.solver_options = dict(solver_options or {})
        self.check_data = bool(check_data)
        self.data_seed = int(data_seed)
        if data is None:
            data = collect_data(env, int(T_data), signal="uniform", seed=self.data_seed)
        if not isinstance(data, IOData):
            raise SafetyFilterError(f"data must be an IOData, got {type(data).__name__}")
        if data.n_u != self.n_u:
            raise SafetyFilterError(f"data have n_u={data.n_u}, the env's U has {self.n_u}")
        self.data = data
        self.n_y = data.n_y
        self.stats: dict[str, int] = {k: 0 for k in (
            "steps", "interventions", "solved", "qp_failures", "fallback_shifted",
            "fallback_stop", "set_switches", "set_switch_rejected")}
        self.episode_stats: dict[str, float] = {}
        self._build()
        self._reset_history(None)

    # ------------------------------------------------------------------ model and QP
    def _build(self) -> None:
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
        aff: AffineDeePC = model.parametrize(
            robust=False, lambda_g=self.lambda_g, output_components=self.output_indices)
        self.aff = aff
        N, nu, Ti, nt = self.N, self.n_u, self.T_ini, self.n_terminal
        npos = len(self.output_indices)
        no = aff.n_omega
        Au, Aut, Ay, Ayt = aff.Au_omega, aff.Au_theta, aff.Ay_omega, aff.Ay_theta
        A0, A0t, Ar, Art = Au[:nu], Aut[:nu], Au[nu:], Aut[nu:]
        H = 2.0 * (A0.T @ A0 + self.u_reg * (Ar.T @ Ar) + aff.H_omega) + 1e-10 * np.eye(no)
        self._G_theta = 2.0 * (A0.T @ A0t + self.u_reg * (Ar.T @ Art) + aff.H_theta)
        self._G_prop = -2.0 * A0.T
        self._g_const = -2.0 * self.u_reg * (Ar.T @ np.tile(self.stop_input, N - 1))
        F = self._grower.F
        nf = F.shape[0]
        self._F = F
        Fu_b = np.kron(np.eye(N), self._Fu)
        F_b = np.kron(np.eye(N), F)
        rows_t = np.arange((N - nt) * nu, N * nu)
        D = np.zeros((nt * npos, N * npos))  # y_{k+1} - y_k for the last nt steps
        for j in range(nt):
            k = N - nt - 1 + j  # array index of y_{N-nt+j} (y_1 at index 0)
            D[j * npos:(j + 1) * npos, k * npos:(k + 1) * npos] = -np.eye(npos)
            D[j * npos:(j + 1) * npos, (k + 1) * npos:(k + 2) * npos] = np.eye(npos)
        C = np.vstack([Fu_b @ Au, F_b @ Ay, Au[rows_t], D @ Ay])
        self._D_theta = np.vstack([Fu_b @ Aut, F_b @ Ayt, Aut[rows_t], D @ Ayt])
        n_in, n_out = Fu_b.shape[0], F_b.shape[0]
        n_eq = rows_t.size + D.shape[0]
        self._rows_out = slice(n_in, n_in + n_out)
        self._ub_const = np.concatenate([
            np.tile(self._fu, N), np.full(n_out, INF),
            np.tile(self.stop_input, nt), np.zeros(D.shape[0])])
        self._lb_const = np.concatenate([
            np.full(n_in + n_out, -INF), np.tile(self.stop_input, nt), np.zeros(D.shape[0])])
        self._eq_rows = slice(n_in + n_out, n_in + n_out + n_eq)
        self._nf = nf
        self._H = H
        self._C = C
        opts = {"eps_abs": 1e-8, "max_iter": 500, **self.solver_options}
        self._qp = PersistentDenseQP(H, C, self._lb_const, self._ub_const, None, **opts)
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------------ history
    def _reset_history(self, y: FloatArray | None) -> None:
        Ti, nu = self.T_ini, self.n_u
        self._theta = np.zeros((nu + self.n_y) * Ti)
        self._theta[: nu * Ti] = np.tile(self.stop_input, Ti)
        if y is not None:
            self._theta[nu * Ti:] = np.tile(y, Ti)  # at rest at y before t = 0
        self._y = y
        self._h: FloatArray | None = None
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
        if self.env.unwrapped.scene is not self.scene:  # options["scene"] changed it
            self.scene = self.env.unwrapped.scene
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
        applied, status, solve_time, fallback = self._project(u_p)
        corr = float(np.linalg.norm(applied - u_p))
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
               "safe_set_h": None if self._h is None else self._h.copy()}
        return applied, rec

    def _solve(self, u_p: FloatArray, h: FloatArray) -> QPSolution:
        th = self._theta
        off = self._D_theta @ th
        ub = self._ub_const - off
        ub[self._rows_out] = np.tile(h, self.N) - off[self._rows_out]
        lb = self._lb_const - off
        g = self._G_theta @ th + self._G_prop @ u_p + self._g_const
        self._qp.update(g=g, l=lb, u=ub)
        return self._qp.solve()

    def _accept(self, sol: QPSolution) -> bool:
        return bool(sol.x is not None and sol.found and sol.primal_residual <= self.primal_tol)

    def _tail(self, p: FloatArray) -> FloatArray:
        if self._plan_y is None:
            return p[None]
        return np.vstack([p[None], self._plan_y[max(self._age - 1, 0):]])

    def _project(self, u_p: FloatArray) -> tuple[FloatArray, str, float, str | None]:
        """The math: choose the set, solve the filter QP, apply the fallback chain.

        Returns
        -------
        applied, status, solve_time, fallback
        """
        assert self._y is not None
        p = self._y[list(self.output_indices)]
        solve_time = 0.0
        sol: QPSolution | None = None
        ok = False
        corr = np.inf
        if self._h is None:
            h0 = self._grower.grow(p, u_p)
            if h0 is not None:
                self._h, self._set_id = h0, self._set_id + 1
        if self._h is not None:
            sol = self._solve(u_p, self._h)
            solve_time += sol.solve_time
            ok = self._accept(sol)
            if ok:
                assert sol.x is not None
                u0 = self.aff.Au_theta[: self.n_u] @ self._theta + self.aff.Au_omega[
                    : self.n_u] @ sol.x
                corr = float(np.linalg.norm(u0 - u_p))
        if not ok or corr > self.pass_tol:
            h_new = self._grower.grow(self._tail(p), u_p)
            if h_new is not None and (self._h is None or not np.allclose(h_new, self._h,
                                                                         atol=1e-9)):
                sol2 = self._solve(u_p, h_new)
                solve_time += sol2.solve_time
                if self._accept(sol2):
                    assert sol2.x is not None
                    u02 = self.aff.Au_theta[: self.n_u] @ self._theta + self.aff.Au_omega[
                        : self.n_u] @ sol2.x
                    c2 = float(np.linalg.norm(u02 - u_p))
                    if not ok or c2 <= corr:
                        sol, ok, corr = sol2, True, c2
                        self._h, self._set_id = h_new, self._set_id + 1
                        self.stats["set_switches"] += 1
                    else:
                        self.stats["set_switch_rejected"] += 1
                else:
                    self.stats["set_switch_rejected"] += 1
                    if sol is None:
                        sol = sol2
        status = "no_safe_set" if sol is None else sol.status
        if ok:
            assert sol is not None and sol.x is not None
            useq, yseq = self.aff.predict(self._theta, sol.x)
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
        opts = {"eps_abs": 1e-8, "max_iter": 500, **self.solver_options}
        self._qp = PersistentDenseQP(self._H, self._C, self._lb_const, self._ub_const, None,
                                     **opts)


def wrap_filter(**kwargs: Any) -> Any:
    """``gym.make_vec(..., wrappers=[wrap_filter(N=10)])`` helper: a picklable wrapper factory."""
    return _FilterFactory(kwargs)


class _FilterFactory:
    def __init__(self, kwargs: dict[str, Any]) -> None:
        self.kwargs = kwargs

    def __call__(self, env: gym.Env[Any, Any]) -> SafetyFilter:
        return SafetyFilter(env, **self.kwargs)
