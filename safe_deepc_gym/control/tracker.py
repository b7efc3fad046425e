"""Data-enabled predictive tracking of a sequence of safe sets (Sec. 5.2-5.4, Algorithm 4).

:class:`DeePCTracker` solves OPT (11) or ROPT (12) (optionally with the quadratic terms of
Remark 5.2) in the exact reduced form of :mod:`safe_deepc_gym.control.deepc` with a persistent,
warm-started ProxQP solver (:mod:`safe_deepc_gym.control.qp`).

Problem solved at time ``t`` with the active set ``Y_i = {y : F y <= h}`` and reference ``y_r``
(on the position components ``output_indices`` of the output only; other components free)::

    min  rho beta_N + beta_reg beta_N^2 + lambda_g ||g||^2 + lambda_sigma ||sigma||^2
         + sum_k ||y_{k|t} - y_r||_Q^2 + ||u_{k|t} - u_ref||_R^2             (Remark 5.2, optional)
         + sum_k ||y^o_{k|t} - y^o_ref||_{Q_other}^2           (other outputs, optional)
    s.t. behavioural model H g = [u_ini; y_ini (+ sigma); u; y]
         F_u u_{k|t} <= f_u                                k = 0..N-1
         F y_{k|t} - beta_k (h - F y_r) <= F y_r           k = 1..N   (contraction, linear)
         F y_t     - beta_0 (h - F y_r) <= F y_r           (measured y_t: a lower bound on beta_0)
         1 >= beta_0 >= beta_1 >= ... >= beta_N >= 0

(sigma: ROPT only; ``y^o`` the non-position output components ``other_outputs``, e.g. the
velocities, attitudes and rates of a quadcopter, pulled towards the equilibrium ``y^o_ref = 0`` to
damp them). With ``lookahead = r`` the ``Q`` term tracks, instead of ``y_r``, the point
``y_t + min(1, r / ||y_r - y_t||) (y_r - y_t)`` (a "carrot" at most ``r`` ahead of the measured
position on the segment to ``y_r``; the contraction constraints and ``beta_N`` keep ``y_r``). With
``output_margin`` the sets ``Y_i`` are the tightened ones (all but the
target), see :meth:`DeePCTracker._tighten_sets`; with ``final_approach`` the set before the target
is contracted onto the target's centre.

Exact elimination of the intermediate betas: the sets ``(1 - beta) y_r + beta Y_i`` are nested
(increasing in ``beta``, as ``y_r`` lies in ``Y_i``) and only ``beta_N`` is costed, so any feasible
``(y, beta_N)`` extends to a feasible monotone chain (``beta_k = 1`` for ``k < N`` works; the
diagnostics report the tightest chain ``beta_k = max_{j >= k} phi(y_j)`` with the gauge ``phi``).
The QP therefore keeps only ``beta_N`` with the constraints ``y_{1..N-1|t}`` in ``Y_i``,
``F y_N - beta_N (h - F y_r) <= F y_r`` and ``0 <= beta_N <= 1``; the ``k = 0`` condition on the
measured ``y_t`` is a feasibility test (``phi(y_t) <= 1``). :meth:`DeePCTracker.direct_qp` keeps
the full chain and the tests check that both give the same first input.

Indexing: with the default ``output_shift=1`` the measured ``y_t`` is the last sample of ``y_ini``
and the N predicted outputs ``y_{1..N|t}`` follow the inputs ``u_{0..N-1|t}``; the paper's
``k = 0`` constraint is applied to the measured ``y_t`` (it only bounds ``beta_0`` from below).
With ``output_shift=0`` the predictions are ``y_{0..N-1|t}`` and prediction ``k`` is paired with
``beta_{k+1}``. If ``y_t`` lies outside the active set (disturbance), the ``beta_0`` bound is
dropped (``diagnostics.outside_set``) and the predictions are still forced into the set.

ROPT caveat: with ``output_shift=1`` the measured ``y_t`` belongs to ``y_ini`` and is softened by
``sigma`` like the older samples, so a large mismatch (``y_t`` far from where the data-consistent
predictions start) is absorbed by the slack instead of making the QP infeasible. Watch
``diagnostics.outside_set`` (``y_t`` not in the active set) and ``sigma_norm``
(``detailed_diagnostics=True``); OPT keeps ``y_ini`` hard and then falls back instead.

Target switching (Algorithm 4): the first active set is the highest-index set containing
``y_0``; afterwards the index increases while ``y_t`` lies in the current and the next set, never
decreases unless ``y_t`` has left the current set (then the highest set containing ``y_t``).
The last set is the target; its reference is its centre (``.center`` or the Chebyshev centre).

Constraint matrices are precomputed per set with a fixed number of rows (sets with fewer facets
are padded with zero rows and ``+INF`` bounds); a set switch updates ``C`` once, every other step
only updates the vectors ``g, l, u`` and warm-starts.

Fallback (never crashes the loop, never silent): if the QP is not solved, its primal residual is
above ``primal_tol`` or the first input leaves ``U``, the tracker applies the previous optimal input
sequence shifted by one step (while it lasts), then ``stop_input`` (default zeros). Each use is
counted in :attr:`DeePCTracker.stats`, flagged in the step diagnostics and warned about once per
episode (``RuntimeWarning``).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog

from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.control.qp import INF, QPSolution, QpsolversQP, make_dense_qp
from safe_deepc_gym.data.iodata import IOData

FloatArray = NDArray[np.float64]

__all__ = ["DeePCTracker", "StepDiagnostics", "TrackerConfigError"]


class TrackerConfigError(ValueError):
    """Invalid tracker configuration (sets, references, weights, shapes)."""


@dataclass
class StepDiagnostics:
    """Per-step record of :class:`DeePCTracker`."""

    t: int
    active_set: int
    switched: bool
    outside_set: bool
    status: str
    fallback: str | None
    action: FloatArray
    betas: FloatArray | None
    solve_time: float
    setup_time: float
    total_time: float
    objective: float
    primal_residual: float
    iterations: int
    sigma_norm: float = float("nan")
    ini_residual: float = 0.0
    predicted_inputs: FloatArray | None = None
    predicted_outputs: FloatArray | None = None


def _ab(poly: Any, name: str) -> tuple[FloatArray, FloatArray]:
    try:
        A = np.asarray(poly.A, dtype=np.float64)
        b = np.asarray(poly.b, dtype=np.float64).ravel()
    except AttributeError:
        if isinstance(poly, tuple) and len(poly) == 2:
            A = np.asarray(poly[0], dtype=np.float64)
            b = np.asarray(poly[1], dtype=np.float64).ravel()
        else:
            raise TrackerConfigError(
                f"{name} must be a polytope with .A and .b or an (A, b) tuple, got "
                f"{type(poly).__name__}"
            ) from None
    if A.ndim != 2 or A.shape[0] != b.shape[0] or not np.all(np.isfinite(A)):
        raise TrackerConfigError(f"{name}: A {A.shape} and b {b.shape} are inconsistent")
    return A, b


def _chebyshev(A: FloatArray, b: FloatArray) -> tuple[FloatArray | None, float]:
    """Chebyshev centre and radius of ``{y : A y <= b}`` (``(None, -inf)`` if empty)."""
    n = A.shape[1]
    norms = np.linalg.norm(A, axis=1)
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack([A, norms[:, None]]), b_ub=b,
                  bounds=[(None, None)] * n + [(None, None)], method="highs")
    if res.status != 0 or res.x is None:
        return None, -np.inf
    return res.x[:n], float(res.x[n])


def _center(poly: Any, A: FloatArray, b: FloatArray) -> FloatArray:
    c = getattr(poly, "center", None)
    if c is not None:
        return np.asarray(c, dtype=np.float64).ravel()
    n = A.shape[1]
    norms = np.linalg.norm(A, axis=1)
    res = linprog(np.r_[np.zeros(n), -1.0], A_ub=np.hstack([A, norms[:, None]]), b_ub=b,
                  bounds=[(None, None)] * n + [(0, None)], method="highs")
    if res.status != 0:
        raise TrackerConfigError("cannot compute the centre of the target set (empty?)")
    return res.x[:n]


class DeePCTracker:
    """Safe-set tracking DeePC policy (Algorithm 4) with an SB3-like ``predict``.

    Parameters
    ----------
    data : IOData
        Offline input-output data (mosaic if several experiments).
    plan : object
        ``plan.sets`` (sequence of polytopes ``.A``, ``.b`` or ``(A, b)`` tuples; the last is
        the target) and ``plan.references`` (array (n_sets - 1, n_pos)).
    T_ini, N : int
        Initial length and horizon.
    robust : bool
        ROPT (12) if True, OPT (11) otherwise.
    lambda_g, lambda_sigma : float
        Regularisation weights (``lambda_g`` default 1e-3 for ROPT, 0 for OPT).
    output_indices : sequence of int, optional
        Output components constrained to the sets (default ``range(n_pos)``).
    input_set : polytope or (A, b), optional
        ``U``; every predicted input is constrained to it. ``None``: unconstrained inputs.
    stop_input : array_like, optional
        Last-resort fallback input (default zeros); must lie in ``U``.
    solver : str
        "proxsuite" (persistent ProxQP, default), "daqp" (:class:`~safe_deepc_gym.control.qp.
        DaqpDenseQP`: persistent DAQP dual active-set model, warm-started, KKT-checked, ProxQP
        fallback; 2.5-4x faster per step, the demo's choice, see docs/online.md),
        "active_set" (:class:`~safe_deepc_gym.control.qp.ActiveSetDenseQP`: the same kind of
        method in numpy) or a qpsolvers backend name (slow path).
    rho : float
        Weight of ``beta_N``.
    Q, R : array_like, optional
        Remark 5.2 weights on ``y_pos - y_r`` (n_pos x n_pos) and ``u - u_ref`` (n_u x n_u);
        scalars mean multiples of the identity. ``None``: pure (11)/(12) objective.
    u_ref : array_like, optional
        Input reference of the ``R`` term (e.g. the hover thrust), default zeros.
    Q_other : array_like or float, optional
        Quadratic weight on the *non-position* output components ``other_outputs`` of every
        predicted output, ``sum_k ||y^o_{k|t} - y_other_ref||_{Q_other}^2`` (a scalar, a
        diagonal (n_other,) or an (n_other, n_other) PSD matrix). Pulls e.g. the velocities,
        attitudes and rates of a quadcopter towards the equilibrium (0) -- damping that a short
        horizon on a chain of integrators needs. ``None`` (default): off, the QP is unchanged.
    other_outputs : sequence of int, optional
        Output components of the ``Q_other`` term (default: every component not in
        ``output_indices``). Must not overlap ``output_indices``.
    y_other_ref : array_like, optional
        Reference of the ``Q_other`` term (n_other,), default zeros (the equilibrium).
    lookahead : float, optional
        Carrot distance (output units, > 0) of the ``Q`` term: it tracks the point of the segment
        from the measured position ``y_t`` to ``y_r`` that is at most ``lookahead`` away from
        ``y_t`` (``y_r`` itself once closer). Without it the unconstrained closed loop is a linear
        feedback, so its speed is proportional to the distance to ``y_r`` (fast far away, an
        exponentially slow final approach); with it the Q term pulls equally hard everywhere
        until ``y_r`` is within ``lookahead``. The constraints and ``beta_N`` still use ``y_r``.
        ``None`` (default): off.
    beta_reg : float
        Quadratic weight on ``beta_N`` (default 1e-3). ``rho beta + beta_reg beta^2`` is strictly
        increasing on ``[0, 1]``, so the pure objective keeps its minimisers in ``beta_N``, and
        the QP is not LP-like (ProxQP failed on every step of noise-free data with 1e-9). The
        objective is also divided by its largest curvature before the solver sees it (same
        minimisers; ``diagnostics.objective`` is in the original units).
    lambda_g_scaling : {"none", "columns"}
        See :mod:`safe_deepc_gym.control.deepc` (``||g||^2`` of a fixed trajectory shrinks like
        ``1/K`` with ``K`` data columns; "columns" multiplies ``lambda_g`` by ``K``).
    output_margin : float
        Constraint tightening in output units (metres): every set but the target shrinks by
        ``m_i = min(output_margin, 0.45 r_i)`` (``r_i`` its Chebyshev radius) along each facet
        normal; the references move to the Chebyshev centres of the tightened intersections
        (margins halved where an intersection would be empty). Attribute ``margins``. 0: off.
    final_approach : bool
        Contract the set before the target onto the target's centre, and use that set's
        constraints while the (small) target is active (default True).
    rank : int, optional
        Truncate the data factorisation to this rank (see :class:`BehavioralModel`).
    predictor : {"deepc", "least_squares"}
        See :meth:`BehavioralModel._parametrize`: "least_squares" uses the least-squares
        prediction (projection regulariser in its limit), robust to noise / mild nonlinearity.
    relative_outputs : bool
        Treat the constrained output components (positions) as translation invariant: the data
        and the initial trajectory are re-centred on their last sample (exact for robots; removes
        the position bias of noisy predictors far from where the data were taken).
    n_x : int, optional
        State-dimension bound used by the data checks.
    output_shift : {1, 0}
        Prediction indexing (module docstring).
    kind : {"hankel", "page"}
    check_data : bool
        Run the data checks (length, excitation, lag).
    refresh_every : int, optional
        Every so many steps, append the online trajectory of the current episode to the data as
        an extra experiment and rebuild the model (online data refresh). ``None``: off.
    obs_to_output : callable, optional
        ``observation -> y_t`` used when ``predict`` gets neither ``output`` nor ``info``.
    set_tol : float
        Tolerance of the set-membership tests of the switching logic.
    primal_tol : float
        Largest accepted primal residual (and input-set violation) of a solution.
    solver_options : dict, optional
        Passed to the solver (``eps_abs``, ``max_iter``, ...).
    detailed_diagnostics : bool
        Also recover ``sigma`` (ROPT slack norm) every step (costs a few extra products).
    """

    def __init__(
        self,
        data: IOData,
        plan: Any,
        *,
        T_ini: int,  # noqa: N803
        N: int,  # noqa: N803
        robust: bool = True,
        lambda_g: float | None = None,
        lambda_sigma: float = 1e4,
        output_indices: Sequence[int] | None = None,
        input_set: Any | None = None,
        stop_input: ArrayLike | None = None,
        solver: str = "proxsuite",
        rho: float = 1.0,
        Q: ArrayLike | float | None = None,  # noqa: N803
        R: ArrayLike | float | None = None,  # noqa: N803
        u_ref: ArrayLike | None = None,
        Q_other: ArrayLike | float | None = None,  # noqa: N803
        other_outputs: Sequence[int] | None = None,
        y_other_ref: ArrayLike | None = None,
        lookahead: float | None = None,
        beta_reg: float = 1e-3,
        lambda_g_scaling: Literal["none", "columns"] = "none",
        output_margin: float = 0.0,
        final_approach: bool = True,
        rank: int | None = None,
        predictor: Literal["deepc", "least_squares"] = "deepc",
        relative_outputs: bool = False,
        n_x: int | None = None,
        output_shift: int = 1,
        kind: Literal["hankel", "page"] = "hankel",
        check_data: bool = True,
        refresh_every: int | None = None,
        obs_to_output: Callable[[Any], ArrayLike] | None = None,
        set_tol: float = 1e-9,
        primal_tol: float = 1e-5,
        solver_options: dict[str, Any] | None = None,
        detailed_diagnostics: bool = False,
    ) -> None:
        if not isinstance(data, IOData):
            raise TrackerConfigError(f"data must be an IOData, got {type(data).__name__}")
        self.data = data
        self.T_ini, self.N = int(T_ini), int(N)
        self.n_u, self.n_y = data.n_u, data.n_y
        self.robust = bool(robust)
        self.lambda_g = float((1e-3 if robust else 0.0) if lambda_g is None else lambda_g)
        self.lambda_sigma = float(lambda_sigma)
        self.lambda_g_scaling = lambda_g_scaling
        self.solver = solver
        self.solver_options = dict(solver_options or {})
        self.rho = float(rho)
        self.beta_reg = float(beta_reg)
        self.output_margin = float(output_margin)
        self.rank = None if rank is None else int(rank)
        self.predictor = predictor
        self.relative_outputs = bool(relative_outputs)
        self.final_approach = bool(final_approach)
        if not np.isfinite(self.output_margin) or self.output_margin < 0:
            raise TrackerConfigError(
                f"output_margin must be a finite distance >= 0 in output units, got {output_margin}"
            )
        if not np.isfinite(self.beta_reg) or self.beta_reg < 0:
            raise TrackerConfigError(f"beta_reg must be finite and >= 0, got {beta_reg}")
        self.set_tol = float(set_tol)
        self.primal_tol = float(primal_tol)
        self.output_shift = int(output_shift)
        self.kind = kind
        self.n_x = n_x
        self.check_data = bool(check_data)
        self.refresh_every = None if refresh_every is None else int(refresh_every)
        self.obs_to_output = obs_to_output
        self.detailed_diagnostics = bool(detailed_diagnostics)
        if self.rho < 0:
            raise TrackerConfigError(f"rho must be >= 0, got {rho}")

        # ------------------------------------------------------------ sets
        sets = list(getattr(plan, "sets", []) or [])
        if not sets:
            raise TrackerConfigError("plan.sets is empty: need at least the target set")
        self._sets = [_ab(s, f"plan.sets[{i}]") for i, s in enumerate(sets)]
        n_pos = self._sets[0][0].shape[1]
        if any(A.shape[1] != n_pos for A, _ in self._sets):
            raise TrackerConfigError(
                f"all sets must have the same dimension, got {[A.shape[1] for A, _ in self._sets]}"
            )
        refs = np.asarray(getattr(plan, "references", np.zeros((0, n_pos))), dtype=np.float64)
        refs = refs.reshape(-1, n_pos) if refs.size else np.zeros((0, n_pos))
        if refs.shape[0] != len(sets) - 1:
            raise TrackerConfigError(
                f"plan.references has {refs.shape[0]} rows, expected n_sets - 1 = {len(sets) - 1}"
            )
        target_ref = _center(sets[-1], *self._sets[-1])
        self.references = np.vstack([refs, target_ref[None]])
        self.n_sets = len(sets)
        self.n_pos = n_pos
        oi = tuple(range(n_pos)) if output_indices is None else tuple(int(i) for i in
                                                                         output_indices)
        if len(oi) != n_pos or any(not 0 <= i < self.n_y for i in oi):
            raise TrackerConfigError(
                f"output_indices {oi} must name {n_pos} components of the {self.n_y} outputs "
                "(the set dimension)"
            )
        self.output_indices = oi
        for i, (A, b) in enumerate(self._sets):
            if np.any(A @ self.references[i] > b + 1e-9):
                raise TrackerConfigError(
                    f"reference {self.references[i]} of set {i} is not in that set: the plan's "
                    "references must lie in their sets (intersection with the next one)"
                )
        self._tighten_sets()

        # ------------------------------------------------------------ inputs
        if input_set is not None:
            self._Fu, self._fu = _ab(input_set, "input_set")
            if self._Fu.shape[1] != self.n_u:
                raise TrackerConfigError(
                    f"input_set has dimension {self._Fu.shape[1]}, data have n_u={self.n_u}"
                )
        else:
            self._Fu, self._fu = np.zeros((0, self.n_u)), np.zeros(0)
        self.stop_input = (np.zeros(self.n_u) if stop_input is None
                           else np.asarray(stop_input, dtype=np.float64).ravel())
        if self.stop_input.shape != (self.n_u,):
            raise TrackerConfigError(f"stop_input must have shape ({self.n_u},)")
        if np.any(self._Fu @ self.stop_input > self._fu + 1e-9):
            raise TrackerConfigError(
                f"stop_input {self.stop_input} is not in the input set U: choose an input in U"
            )
        self.u_ref = (np.zeros(self.n_u) if u_ref is None
                      else np.asarray(u_ref, dtype=np.float64).ravel())
        self._Q = self._weight(Q, n_pos, "Q")
        self._R = self._weight(R, self.n_u, "R")
        self._init_other(Q_other, other_outputs, y_other_ref)
        if lookahead is not None and (not np.isfinite(lookahead) or float(lookahead) <= 0):
            raise TrackerConfigError(
                "lookahead must be a finite distance > 0 in output units (or None), got "
                f"{lookahead}"
            )
        self.lookahead = None if lookahead is None else float(lookahead)

        self._build(data)
        self.stats: dict[str, int] = {}
        self.diagnostics: list[StepDiagnostics] = []
        self.reset()

    # ----------------------------------------------------------------- setup
    def _tighten_sets(self) -> None:
        """Tightened sets (``output_margin``) for the QP and the switching; final approach.

        With ``output_margin = m > 0`` every set but the target is shrunk to
        ``{y : F y <= h - m_i ||F_row||}`` with ``m_i = min(m, 0.45 r_i)`` (``r_i`` its Chebyshev
        radius: a thin set keeps some interior), and the references are moved to the Chebyshev
        centres of the tightened intersections ``set_i ∩ set_{i+1}`` (the deepest points of the
        overlap, where the switch happens; for the last pair the intersection with the target).
        If a tightened intersection is empty, the margins of both sets are halved until it is
        not (at worst back to the plan's sets and references). The target is never tightened.
        """
        n = self.n_sets
        self.margins = np.zeros(n)
        norms_all = []
        for F, _h in self._sets:
            nr = np.linalg.norm(F, axis=1)
            norms_all.append(np.where(nr > 0, nr, 1.0))
        # facets whose outside (up to the margin) lies in a neighbouring set need no tightening:
        # crossing them enters another safe set
        self.facet_weights = [np.ones(F.shape[0]) for F, _ in self._sets]
        if self.output_margin > 0.0 and n >= 2:
            for i in range(n - 1):
                F, h = self._sets[i]
                r_i = _chebyshev(F, h)[1]
                self.margins[i] = max(0.0, min(self.output_margin, 0.45 * r_i))
                self.facet_weights[i] = self._uncovered_facets(i, self.margins[i])
            refs = self.references.copy()
            wts = self.facet_weights
            for i in range(n - 1):
                for _ in range(30):
                    Fa, ha = self._sets[i]
                    Fb, hb = self._sets[i + 1]
                    A = np.vstack([Fa, Fb])
                    b = np.concatenate([ha - self.margins[i] * wts[i] * norms_all[i],
                                        hb - self.margins[i + 1] * wts[i + 1] * norms_all[i + 1]])
                    c, r = _chebyshev(A, b)
                    if c is not None and r > 1e-9:
                        refs[i] = c
                        break
                    self.margins[i] *= 0.5
                    self.margins[i + 1] *= 0.5
                    if self.margins[i] < 1e-6 and self.margins[i + 1] < 1e-6:
                        self.margins[i] = self.margins[i + 1] = 0.0
                        refs[i] = self.references[i]
                        break
            self.references = refs
        qsets = [(F, h - self.margins[i] * self.facet_weights[i] * norms_all[i])
                 for i, (F, h) in enumerate(self._sets)]
        # membership tests of the switching logic use the tightened sets
        self._switch_sets = qsets
        self._F_all = np.vstack([A for A, _ in qsets])
        self._h_all = np.concatenate([b for _, b in qsets])
        self._set_offsets = np.cumsum([0] + [A.shape[0] for A, _ in qsets[:-1]])
        # final approach: the set before the target is contracted onto the target centre, and
        # while the target is active its constraints are those of the (larger, safe) set before
        # it, so a tiny target never makes the QP infeasible under noise
        self._qp_sets = list(qsets)
        self.qp_references = self.references.copy()
        c = self.references[-1]
        self.final_approach_active = False
        if self.final_approach and n >= 2:
            Fp, hp = qsets[n - 2]
            if np.all(Fp @ c <= hp - 1e-12):
                self.final_approach_active = True
                self.qp_references[n - 2] = c
                self._qp_sets[n - 1] = (Fp, hp)

    def _uncovered_facets(self, i: int, m: float) -> FloatArray:
        """1 for each facet of set ``i`` to tighten, 0 if its outside lies in a neighbour.

        A facet is covered when all its vertices, pushed outwards by ``m`` along the facet
        normal, lie in set ``i - 1`` or all in set ``i + 1`` (convexity makes this sufficient).
        """
        F, h = self._sets[i]
        w = np.ones(F.shape[0])
        if m <= 0.0:
            return w
        try:
            from safe_deepc_gym.geometry import Polytope

            V = Polytope(F, h).vertices()
        except Exception:  # noqa: BLE001 - no vertices (unbounded/degenerate): tighten all
            return w
        norms = np.linalg.norm(F, axis=1)
        nbrs = [self._sets[k] for k in (i - 1, i + 1) if 0 <= k < self.n_sets]
        for f in range(F.shape[0]):
            on = np.abs(V @ F[f] - h[f]) <= 1e-9 * max(1.0, abs(h[f]))
            if not np.any(on) or norms[f] == 0:
                continue
            P = V[on] + (1.0001 * m) * F[f] / norms[f]
            for Fn, hn in nbrs:
                if np.all(P @ Fn.T <= hn + 1e-12):
                    w[f] = 0.0
                    break
        return w

    def _init_other(self, Q_other: ArrayLike | float | None,  # noqa: N803
                     other_outputs: Sequence[int] | None, y_other_ref: ArrayLike | None) -> None:
        """Validate the ``Q_other`` term (weights on the non-position output components)."""
        if other_outputs is None:
            oo = tuple(c for c in range(self.n_y) if c not in self.output_indices)
        else:
            oo = tuple(int(c) for c in other_outputs)
        if (any(not 0 <= c < self.n_y for c in oo) or len(set(oo)) != len(oo)
                or set(oo) & set(self.output_indices)):
            raise TrackerConfigError(
                f"other_outputs {oo} must be distinct output indices in [0, {self.n_y}) that are "
                f"not position components {self.output_indices}"
            )
        if Q_other is None:
            self.other_outputs: tuple[int, ...] = ()
            self._Q_other = np.zeros((0, 0))
            self.y_other_ref = np.zeros(0)
            return
        if not oo:
            raise TrackerConfigError(
                "Q_other is given but there are no other output components (every output is a "
                "position component): drop Q_other or pass other_outputs"
            )
        if not np.all(np.isfinite(np.asarray(Q_other, dtype=np.float64))):
            raise TrackerConfigError(f"Q_other must be finite, got {Q_other}")
        self.other_outputs = oo
        self._Q_other = self._weight(Q_other, len(oo), "Q_other")
        ref = (np.zeros(len(oo)) if y_other_ref is None
               else np.asarray(y_other_ref, dtype=np.float64).ravel())
        if ref.shape != (len(oo),) or not np.all(np.isfinite(ref)):
            raise TrackerConfigError(
                f"y_other_ref must be {len(oo)} finite values (one per other output), got shape "
                f"{ref.shape}"
            )
        self.y_other_ref = ref

    @staticmethod
    def _weight(W: ArrayLike | float | None, n: int, name: str) -> FloatArray:
        if W is None:
            return np.zeros((n, n))
        a = np.asarray(W, dtype=np.float64)
        if a.ndim == 0:
            a = float(a) * np.eye(n)
        elif a.ndim == 1:
            a = np.diag(a)
        if a.shape != (n, n) or np.any(np.linalg.eigvalsh(0.5 * (a + a.T)) < -1e-12):
            raise TrackerConfigError(f"{name} must be a PSD ({n}, {n}) matrix, got {a.shape}")
        return 0.5 * (a + a.T)

    def _build(self, data: IOData) -> None:
        t0 = time.perf_counter()
        self.model = BehavioralModel(
            data, self.T_ini, self.N, n_x=self.n_x, output_shift=self.output_shift,
            kind=self.kind, check=self.check_data, rank=self.rank,
            relative_outputs=self.output_indices if self.relative_outputs else None,
        )
        comps = self.output_indices + self.other_outputs
        aff_all = self.model.parametrize(
            robust=self.robust, lambda_g=self.lambda_g, lambda_sigma=self.lambda_sigma,
            output_components=comps, lambda_g_scaling=self.lambda_g_scaling,
            predictor=self.predictor,
        )
        N, npos = self.N, self.n_pos
        n_c = len(comps)
        pos_rows = np.array([k * n_c + j for k in range(N) for j in range(npos)], dtype=int)
        oth_rows = np.array([k * n_c + j for k in range(N) for j in range(npos, n_c)],
                            dtype=int)
        # the constrained position rows; the other rows (Q_other) are kept separately
        self.aff: AffineDeePC = aff_all if not self.other_outputs else replace(
            aff_all, output_components=self.output_indices,
            Ay_theta=aff_all.Ay_theta[pos_rows], Ay_omega=aff_all.Ay_omega[pos_rows],
        )
        self._Ao_theta = aff_all.Ay_theta[oth_rows]
        self._Ao_omega = aff_all.Ay_omega[oth_rows]
        aff = self.aff
        no = aff.n_omega
        # decision variables [omega; beta_N] (intermediate betas eliminated exactly)
        self.n_var = no + 1
        Rb = np.kron(np.eye(N), self._R)
        Qb = np.kron(np.eye(N), self._Q)
        Qob = np.kron(np.eye(N), self._Q_other)
        H = np.zeros((self.n_var, self.n_var))
        H[:no, :no] = 2.0 * (aff.H_omega + aff.Au_omega.T @ Rb @ aff.Au_omega
                             + aff.Ay_omega.T @ Qb @ aff.Ay_omega
                             + self._Ao_omega.T @ Qob @ self._Ao_omega)
        H[no, no] = 2.0 * self.beta_reg
        # objective scaling (same minimisers): the solver sees cost / obj_scale_inv, so that the
        # largest curvature or the beta weight is 1 (a stiff lambda_sigma otherwise makes ProxQP
        # stall on the nearly linear pure objective)
        k = 1.0 / max(float(np.max(np.abs(H))), abs(self.rho), 1e-12)
        self._obj_scale = k
        H = k * H
        self._H = 0.5 * (H + H.T)
        self._G_theta = 2.0 * k * (aff.H_theta + aff.Au_omega.T @ Rb @ aff.Au_theta
                                   + aff.Ay_omega.T @ Qb @ aff.Ay_theta
                                   + self._Ao_omega.T @ Qob @ self._Ao_theta)
        # linear term of the Q part per unit shift of its reference (lookahead)
        self._Mq = -2.0 * k * aff.Ay_omega.T @ Qb @ np.kron(np.ones((N, 1)), np.eye(npos))
        g_u = -2.0 * k * (aff.Au_omega.T @ Rb @ np.tile(self.u_ref, N)
                          + self._Ao_omega.T @ Qob @ np.tile(self.y_other_ref, N))
        # rows: inputs (nfu N), outputs (nF N, padded), beta_N bounds (1)
        nfu = self._Fu.shape[0]
        nF = max(A.shape[0] for A, _ in self._qp_sets)
        self._nF = nF
        self._rows = {"u": slice(0, nfu * N), "y": slice(nfu * N, nfu * N + nF * N),
                      "b": slice(nfu * N + nF * N, nfu * N + nF * N + 1)}
        self.n_con = nfu * N + nF * N + 1
        Fu_b = np.kron(np.eye(N), self._Fu)
        self._Cu_theta = Fu_b @ aff.Au_theta
        self._fu_tile = np.tile(self._fu, N)
        C_common = np.zeros((self.n_con, self.n_var))
        C_common[self._rows["u"], :no] = Fu_b @ aff.Au_omega
        C_common[self._rows["b"].start, no] = 1.0
        self._per_set = []
        y0 = self._rows["y"].start
        for j, (F, h) in enumerate(self._qp_sets):
            yr = self.qp_references[j]
            nf = F.shape[0]
            Fp = np.zeros((nF, npos))
            Fp[:nf] = F
            Fb = np.kron(np.eye(N), Fp)
            C = C_common.copy()
            C[self._rows["y"], :no] = Fb @ aff.Ay_omega
            d = h - F @ yr
            # terminal contraction F y_N - beta_N (h - F y_r) <= F y_r
            C[y0 + (N - 1) * nF: y0 + (N - 1) * nF + nf, no] = -d
            rhs = np.full((N, nF), INF)
            rhs[: N - 1, :nf] = h  # y_{1..N-1} in the set (beta_k = 1 is optimal-feasible)
            rhs[N - 1, :nf] = F @ yr
            self._per_set.append({
                "C": C,
                "Cy_theta": Fb @ aff.Ay_theta,
                "rhs": rhs.ravel(),
                "g0": -2.0 * k * aff.Ay_omega.T @ Qb @ np.tile(yr, N) + g_u,
                "F": F, "h": h, "yr": yr, "d": d, "Fyr": F @ yr,
                # rows with y_r on the facet (d = 0) act as hard bounds: gauge inf if violated
                "inv_d": np.where(d > 1e-12, 1.0 / np.maximum(d, 1e-12), 1e12),
            })
        self._l = np.full(self.n_con, -INF)
        self._u = np.full(self.n_con, INF)
        self._l[self._rows["b"]] = 0.0
        self._u[self._rows["b"]] = 1.0
        self._g = np.zeros(self.n_var)
        self._g[no] = k * self.rho
        self._qp_set = 0
        self._qp = make_dense_qp(self._H, self._per_set[0]["C"], self._l, self._u, self._g,
                                 solver=self.solver, **self.solver_options)
        if hasattr(self._qp, "shift_warm_start"):  # active-set solver: cache every set's rows
            for ps in self._per_set[::-1]:
                self._qp.update(C=ps["C"])
            self._qp.solve()
        self.build_time = time.perf_counter() - t0

    # ------------------------------------------------------------- episodes
    def reset(self) -> None:
        """Start a new episode: clear the history, the active set and the fallback state."""
        self._u_hist: FloatArray | None = None
        self._y_hist: FloatArray | None = None
        self._pending_u: FloatArray | None = None
        self._fresh = False
        self._active: int | None = None
        self._prev_useq: FloatArray | None = None
        self._shift = 0
        self._warned = False
        self._t = 0
        self._online_u: list[FloatArray] = []
        self._online_y: list[FloatArray] = []
        self._qp.reset_warm_start()
        for k in ("steps", "solved", "fallback_shifted", "fallback_stop", "switches", "outside"):
            self.stats.setdefault(k, 0)

    def _push(self, u: FloatArray | None, y: FloatArray | None) -> None:
        if u is not None and self._u_hist is not None:
            self._u_hist[:-1] = self._u_hist[1:]
            self._u_hist[-1] = u
            if self.refresh_every:
                self._online_u.append(u)
        if y is not None and self._y_hist is not None:
            self._y_hist[:-1] = self._y_hist[1:]
            self._y_hist[-1] = y
            if self.refresh_every:
                self._online_y.append(y)

    def _init_history(self, y: FloatArray) -> None:
        # assumption: the system rested at y under the stop input before t = 0
        self._u_hist = np.tile(self.stop_input, (self.T_ini, 1))
        self._y_hist = np.tile(y, (self.T_ini + 1, 1))
        self._online_y = [y]
        self._online_u = []

    def set_history(self, u_ini: ArrayLike, y_ini: ArrayLike) -> None:
        """Set the initial trajectory explicitly.

        Parameters
        ----------
        u_ini : array_like (T_ini, n_u)
            ``u_{t-T_ini..t-1}``.
        y_ini : array_like (T_ini + 1, n_y)
            ``y_{t-T_ini..t}`` (the last row is the current output).
        """
        u = np.asarray(u_ini, dtype=np.float64).reshape(self.T_ini, self.n_u)
        y = np.asarray(y_ini, dtype=np.float64).reshape(self.T_ini + 1, self.n_y)
        self._u_hist, self._y_hist = u.copy(), y.copy()
        self._pending_u = None
        self._fresh = True

    def observe(self, u: ArrayLike, y: ArrayLike) -> None:
        """Record a transition: input ``u`` was applied at the current time, then ``y`` measured.

        Use it when the applied input differs from the returned action (a safety filter, a
        different controller during warm-up) or to fill the history; the next ``predict`` then
        uses ``y`` as the current output.

        Parameters
        ----------
        u : array_like (n_u,)
        y : array_like (n_y,)
        """
        uu = np.asarray(u, dtype=np.float64).ravel()
        yy = np.asarray(y, dtype=np.float64).ravel()
        if uu.shape != (self.n_u,) or yy.shape != (self.n_y,):
            raise TrackerConfigError(
                f"observe expects u ({self.n_u},) and y ({self.n_y},), got {uu.shape}, {yy.shape}"
            )
        if self._y_hist is None:
            self._init_history(yy)
            self._fresh = True
            return
        self._push(uu, yy)
        self._pending_u = None
        self._fresh = True

    # ------------------------------------------------------------ switching
    def _contains(self, j: int, p: FloatArray) -> bool:
        F, h = self._switch_sets[j]
        return bool(np.all(F @ p <= h + self.set_tol))

    def _inside_all(self, p: FloatArray) -> NDArray[np.bool_]:
        """Boolean array: which sets contain ``p`` (one matrix-vector product)."""
        viol = self._F_all @ p - self._h_all
        return np.maximum.reduceat(viol, self._set_offsets) <= self.set_tol

    def _update_active(self, p: FloatArray) -> tuple[bool, bool]:
        prev = self._active
        inside_mask = self._inside_all(p)
        inside = np.flatnonzero(inside_mask).tolist()
        if prev is None:
            self._active = max(inside) if inside else 0
            return False, not inside
        i = prev
        if inside_mask[i]:
            while i + 1 < self.n_sets and inside_mask[i + 1]:
                i += 1
            outside = False
        elif inside:
            i = max(inside)
            outside = False
        else:
            outside = True
        self._active = i
        return i != prev, outside

    @property
    def active_set(self) -> int | None:
        """Index of the active safe set (``None`` before the first step)."""
        return self._active

    # -------------------------------------------------------------- predict
    def _read_output(self, observation: Any, output: ArrayLike | None,
                     info: dict[str, Any] | None) -> FloatArray:
        if output is not None:
            y = np.asarray(output, dtype=np.float64).ravel()
        elif info is not None and "output" in info:
            y = np.asarray(info["output"], dtype=np.float64).ravel()
        elif self.obs_to_output is not None:
            y = np.asarray(self.obs_to_output(observation), dtype=np.float64).ravel()
        elif isinstance(observation, dict) and "output" in observation:
            y = np.asarray(observation["output"], dtype=np.float64).ravel()
        else:
            y = np.asarray(observation, dtype=np.float64).ravel()
        if y.shape != (self.n_y,):
            raise TrackerConfigError(
                f"the output must have {self.n_y} entries, got shape {y.shape}: pass "
                "predict(obs, output=info['output']) or obs_to_output=... to the tracker"
            )
        return y

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
        *,
        output: ArrayLike | None = None,
        info: dict[str, Any] | None = None,
    ) -> tuple[FloatArray, Any]:
        """Compute the input for the current output (SB3 ``predict`` signature).

        Parameters
        ----------
        observation : Any
            The environment observation. The output ``y_t`` is taken, in this order, from
            ``output``, ``info["output"]``, ``obs_to_output(observation)``,
            ``observation["output"]`` (dict observations) or the observation itself (must have
            ``n_y`` entries).
        state : Any
            Passed through unchanged (SB3 compatibility).
        episode_start : bool or array, optional
            If true, :meth:`reset` first.
        deterministic : bool
            Ignored (the policy is deterministic).
        output : array_like (n_y,), optional
            The measured output ``y_t``.
        info : dict, optional
            The last ``info`` of the environment.

        Returns
        -------
        action : ndarray (n_u,)
        state : Any
        """
        if episode_start is not None and bool(np.any(episode_start)):
            self.reset()
        t_start = time.perf_counter()
        y = self._read_output(observation, output, info)
        if self._y_hist is None:
            self._init_history(y)
        elif self._pending_u is not None:
            self._push(self._pending_u, y)
        elif self._fresh:
            assert self._y_hist is not None
            self._y_hist[-1] = y
        else:  # predict called twice without a step: replace the current output
            assert self._y_hist is not None
            self._y_hist[-1] = y
        self._fresh = False
        if (self.refresh_every and self._t > 0 and self._t % self.refresh_every == 0
                and len(self._online_u) >= self.T_ini + self.N + 1):
            self._refresh()
        action, diag = self._step(y, t_start)
        self._pending_u = action.copy()
        self._t += 1
        self.diagnostics.append(diag)
        return action, state

    def __call__(self, y: ArrayLike) -> FloatArray:
        """Shorthand for ``predict(None, output=y)[0]``."""
        return self.predict(None, output=y)[0]

    # ------------------------------------------------------------ one step
    def current_theta(self) -> FloatArray:
        """``theta = [u_ini; y_ini]`` of the current history (physical units)."""
        assert self._u_hist is not None and self._y_hist is not None
        yi = self._y_hist[1:] if self.output_shift == 1 else self._y_hist[:-1]
        return np.concatenate([self._u_hist.ravel(), yi.ravel()])

    def _step(self, y: FloatArray, t_start: float) -> tuple[FloatArray, StepDiagnostics]:
        p = y[list(self.output_indices)]
        self._last_p = p
        switched, outside = self._update_active(p)
        j = int(self._active or 0)
        self.stats["steps"] += 1
        self.stats["switches"] += int(switched)
        self.stats["outside"] += int(outside)
        ps = self._per_set[j]
        theta = self.current_theta()
        no = self.aff.n_omega
        t0 = time.perf_counter()
        g = self._g
        g[:no] = self._G_theta @ theta + ps["g0"]
        if self.lookahead is not None:
            g[:no] += self._Mq @ (self.q_reference(j, p) - ps["yr"])
        u = self._u
        u[self._rows["u"]] = self._fu_tile - self._Cu_theta @ theta
        u[self._rows["y"]] = ps["rhs"] - ps["Cy_theta"] @ theta
        # contraction at k = 0 on the measured output: feasible iff phi(y_t) <= 1, i.e. y_t in Y_j
        if not self._contains(j, p):
            outside = True
        kw: dict[str, Any] = {"g": g, "u": u}
        if j != self._qp_set:
            kw["C"] = ps["C"]
            self._qp_set = j
        self._qp.update(**kw)
        prep = time.perf_counter() - t0
        sol = self._qp.solve()
        return self._finish(sol, theta, j, switched, outside, prep, t_start)

    def q_reference(self, j: int, p: ArrayLike) -> FloatArray:
        """Reference of the ``Q`` term for active set ``j`` at position ``p`` (``lookahead``).

        Parameters
        ----------
        j : int
            Active set index.
        p : array_like (n_pos,)
            Measured position components of the output.

        Returns
        -------
        ndarray (n_pos,)
            ``qp_references[j]`` without ``lookahead``; otherwise the point of the segment from
            ``p`` to it at distance at most ``lookahead`` from ``p``.
        """
        yr = self.qp_references[j]
        if self.lookahead is None:
            return yr.copy()
        pp = np.asarray(p, dtype=np.float64).ravel()
        d = yr - pp
        n = float(np.linalg.norm(d))
        return yr.copy() if n <= self.lookahead else pp + (self.lookahead / n) * d

    @staticmethod
    def _gauge(ps: dict[str, Any], P: FloatArray) -> FloatArray:
        """Smallest beta with ``y in (1 - beta) y_r + beta Y`` for rows of ``P`` (inf if none)."""
        viol = P @ ps["F"].T - ps["Fyr"]
        return np.maximum((viol * ps["inv_d"]).max(axis=1), 0.0)

    def _beta_chain(self, ps: dict[str, Any], yseq: FloatArray, beta_N: float,  # noqa: N803
                    p: FloatArray) -> FloatArray:
        """Tightest monotone betas ``beta_k = max_{j>=k} phi(y_j)`` of a solution (diagnostics)."""
        phi = np.concatenate([self._gauge(ps, p[None]), self._gauge(ps, yseq)])
        phi[-1] = max(phi[-1], beta_N)
        return np.minimum(np.maximum.accumulate(phi[::-1])[::-1], 1.0)

    def _finish(self, sol: QPSolution, theta: FloatArray, j: int, switched: bool,
                outside: bool, prep: float, t_start: float) -> tuple[FloatArray, StepDiagnostics]:
        no = self.aff.n_omega
        fallback: str | None = None
        useq = yseq = betas = None
        ok = sol.x is not None and sol.found and sol.primal_residual <= self.primal_tol
        if ok:
            assert sol.x is not None
            omega = sol.x[:no]
            useq, yseq = self.aff.predict(theta, omega)
            betas = self._beta_chain(self._per_set[j], yseq, float(sol.x[no]),
                                     self._last_p)
            if self._Fu.shape[0] and np.any(self._Fu @ useq[0] > self._fu + self.primal_tol):
                ok = False
        if ok:
            assert useq is not None
            action = useq[0].copy()
            self._prev_useq = useq
            self._shift = 0
            self.stats["solved"] += 1
        else:
            self._qp.reset_warm_start()
            if self._prev_useq is not None and self._shift + 1 < self.N:
                self._shift += 1
                action = self._prev_useq[self._shift].copy()
                fallback = "shifted"
                self.stats["fallback_shifted"] += 1
            else:
                action = self.stop_input.copy()
                fallback = "stop"
                self.stats["fallback_stop"] += 1
            if not self._warned:
                warnings.warn(
                    f"DeePCTracker: QP not solved at step {self._t} (status {sol.status}, "
                    f"residual {sol.primal_residual:.2e}); applying the {fallback} fallback input",
                    RuntimeWarning, stacklevel=3,
                )
                self._warned = True
        sigma_norm = float("nan")
        ini_res = 0.0
        if ok and self.robust and self.detailed_diagnostics:
            assert sol.x is not None
            rec = self.aff.recover(theta, sol.x[:no])
            sigma = rec["sigma"]
            sigma_norm = float(np.linalg.norm(sigma)) if sigma is not None else float("nan")
        if not self.robust:
            ini_res = float(np.max(np.abs(self.aff.ini_residual_map @ theta), initial=0.0))
        diag = StepDiagnostics(
            t=self._t, active_set=j, switched=switched, outside_set=outside, status=sol.status,
            fallback=fallback, action=action.copy(), betas=betas,
            solve_time=sol.solve_time, setup_time=prep + sol.setup_time,
            total_time=time.perf_counter() - t_start, objective=sol.objective / self._obj_scale,
            primal_residual=sol.primal_residual, iterations=sol.iterations,
            sigma_norm=sigma_norm, ini_residual=ini_res, predicted_inputs=useq,
            predicted_outputs=yseq,
        )
        return action, diag

    @property
    def last_diagnostics(self) -> StepDiagnostics | None:
        """Diagnostics of the most recent step."""
        return self.diagnostics[-1] if self.diagnostics else None

    # -------------------------------------------------------- data refresh
    def update_data(self, data: IOData) -> None:
        """Replace the offline data and rebuild the model and the QP (history is kept)."""
        self.data = data
        self._build(data)

    def _refresh(self) -> None:
        n = min(len(self._online_u), len(self._online_y) - 1)
        if n < self.T_ini + self.N + 1:
            return
        u = np.array(self._online_u[-n:])
        y = np.array(self._online_y[-n - 1: -1])
        base = self.data
        self._build(base.append_experiment(u, y))
        self._qp_set = 0
        self._qp.update(C=self._per_set[0]["C"])

    # ---------------------------------------------------- cross-check forms
    def direct_qp(self, theta: ArrayLike | None = None, set_index: int | None = None,
                  y_t: ArrayLike | None = None) -> tuple[QpsolversQP, Callable[[FloatArray],
                                                                                  FloatArray]]:
        """The same problem in the *direct* formulation (decision variable ``g``), for checks.

        Variables ``[g (K); sigma (n_y T_ini, ROPT only); beta (N + 1)]`` with ``u = U_f g`` and
        ``y = Y_f g`` substituted; equality rows enter as ``l = u`` rows. Its size grows with
        the number of data columns ``K``.

        Parameters
        ----------
        theta : array_like, optional
            Initial trajectory (default: the current history).
        set_index : int, optional
            Active set (default: the current one).
        y_t : array_like, optional
            Current output (default: the last of the history).

        Returns
        -------
        qp : QpsolversQP
            Solve with ``qp.solve()`` (backend "clarabel"; change ``qp.solver_name``).
        first_inputs : callable
            Maps the solution ``x`` to the predicted inputs (N, n_u).
        """
        th = self.current_theta() if theta is None else np.asarray(theta, float).ravel()
        j = int(self._active or 0) if set_index is None else int(set_index)
        assert self._y_hist is not None or y_t is not None
        yt = (self._y_hist[-1] if y_t is None else np.asarray(y_t, float).ravel())  # type: ignore[index]
        p = yt[list(self.output_indices)]
        B = self.model.blocks
        K, N, nu, ny, Ti = B.n_cols, self.N, self.n_u, self.n_y, self.T_ini
        lam_g = self.aff.lambda_g
        ns = ny * Ti if self.robust else 0
        nb = N + 1
        n = K + ns + nb
        sel = np.array([k * ny + c for k in range(N) for c in self.output_indices], dtype=int)
        Uf, Ysel = B.Uf, B.Yf[sel]
        Rb = np.kron(np.eye(N), self._R)
        Qb = np.kron(np.eye(N), self._Q)
        F, h = self._qp_sets[j]
        yr = self.qp_references[j]
        yq = self.q_reference(j, p)
        if self.model.relative_outputs:
            # the data are re-centred: work in coordinates relative to the last y_ini sample
            off = np.zeros(ny)
            last = th[nu * Ti:].reshape(Ti, ny)[-1]
            for c in self.model.relative_outputs:
                off[c] = last[c]
            th = th.copy()
            th[nu * Ti:] = (th[nu * Ti:].reshape(Ti, ny) - off).ravel()
            off_sel = off[list(self.output_indices)]
            yr, h, p, yq = yr - off_sel, h - F @ off_sel, p - off_sel, yq - off_sel
        sel_o = np.array([k * ny + c for k in range(N) for c in self.other_outputs], dtype=int)
        Yo = B.Yf[sel_o]
        Qob = np.kron(np.eye(N), self._Q_other)
        H = np.zeros((n, n))
        H[:K, :K] = 2.0 * (lam_g * np.eye(K) + Uf.T @ Rb @ Uf + Ysel.T @ Qb @ Ysel
                           + Yo.T @ Qob @ Yo)
        if ns:
            H[K:K + ns, K:K + ns] = 2.0 * self.lambda_sigma * np.eye(ns)
        H[K + ns + N, K + ns + N] = 2.0 * self.beta_reg  # beta_reg on beta_N only, as reduced
        g = np.zeros(n)
        g[:K] = -2.0 * (Uf.T @ Rb @ np.tile(self.u_ref, N) + Ysel.T @ Qb @ np.tile(yq, N)
                        + Yo.T @ Qob @ np.tile(self.y_other_ref, N))
        g[K + ns + N] = self.rho
        rows_C, rows_l, rows_u = [], [], []
        u_ini, y_ini = th[: nu * Ti], th[nu * Ti:]
        Ceq = np.zeros((nu * Ti, n))
        Ceq[:, :K] = B.Up
        rows_C.append(Ceq)
        rows_l.append(u_ini)
        rows_u.append(u_ini)
        Ceq = np.zeros((ny * Ti, n))
        Ceq[:, :K] = B.Yp
        if ns:
            Ceq[:, K:K + ns] = -np.eye(ns)
        rows_C.append(Ceq)
        rows_l.append(y_ini)
        rows_u.append(y_ini)
        if self._Fu.shape[0]:
            Ci = np.zeros((N * self._Fu.shape[0], n))
            Ci[:, :K] = np.kron(np.eye(N), self._Fu) @ Uf
            rows_C.append(Ci)
            rows_l.append(np.full(Ci.shape[0], -INF))
            rows_u.append(np.tile(self._fu, N))
        nf = F.shape[0]
        d = h - F @ yr
        Cy = np.zeros((N * nf, n))
        Cy[:, :K] = np.kron(np.eye(N), F) @ Ysel
        for k in range(N):
            Cy[k * nf:(k + 1) * nf, K + ns + k + 1] = -d
        rows_C.append(Cy)
        rows_l.append(np.full(N * nf, -INF))
        rows_u.append(np.tile(F @ yr, N))
        Cb = np.zeros((nb, n))
        Cb[:, K + ns:] = np.eye(nb)
        viol = F @ p - F @ yr
        pos = d > 1e-12
        c0 = float(np.max(viol[pos] / d[pos])) if np.any(pos) else 0.0
        lb = np.zeros(nb)
        lb[0] = min(max(c0, 0.0), 1.0) if c0 <= 1.0 + 1e-9 else 0.0
        rows_C.append(Cb)
        rows_l.append(lb)
        rows_u.append(np.ones(nb))
        Cm = np.zeros((N, n))
        Cm[np.arange(N), K + ns + np.arange(N) + 1] = 1.0
        Cm[np.arange(N), K + ns + np.arange(N)] = -1.0
        rows_C.append(Cm)
        rows_l.append(np.full(N, -INF))
        rows_u.append(np.zeros(N))
        qp = QpsolversQP(H, np.vstack(rows_C), np.concatenate(rows_l), np.concatenate(rows_u),
                         g, solver="clarabel")

        def first_inputs(x: FloatArray) -> FloatArray:
            return (Uf @ x[:K]).reshape(N, nu)

        return qp, first_inputs
