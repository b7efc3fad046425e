"""Independent check of a tracking QP's solution against the constraints of OPT (11) / ROPT (12).

A solver's status is not a certificate: a backend may report "solved" for a vector that violates
the constraints (a bug, a stale warm start, a tolerance mismatch). :func:`certify_solution`
re-derives the predicted sequences from the returned ``[omega; beta_N]`` with the predictor
(``u_f = Au_theta theta + Au_omega omega``, ``y = Ay_theta theta + Ay_omega omega``, not the
solver's rows) and checks, in physical units, with the absolute tolerance ``tol``:

* every entry is finite and ``0 <= beta_N <= 1``;
* every predicted input in ``U``: ``F_u u_{k|t} <= f_u`` (``k = 0..N-1``);
* every predicted output in the active (tightened) set, ``F y_{k|t} <= h`` (``k = 1..N-1``),
  and the terminal contraction ``F y_{N|t} <= F y_r + beta_N (h - F y_r)``; together with
  ``beta_0 = 1`` this is a monotone chain ``1 >= beta_1 >= ... >= beta_N >= 0`` (the tightest
  one, :func:`~safe_deepc_gym.control.contraction.beta_chain`, is returned for diagnostics).

:class:`SolutionCertifier` holds these tests of every safe set as one matrix on
``[theta; omega; beta_N]``, composed once from the predictor maps ``Au``/``Ay``, ``F``, ``h``
and ``U`` (never from the solver's rows): a step costs one matrix-vector product and one maximum,
and only a failed step looks at the tests one by one (for the first failed one).

The tracker applies a solution only when the check passes; otherwise the step is a counted
fallback with status ``"rejected"`` and the failed test in ``StepDiagnostics.certificate``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.contraction import SetRows, beta_chain
from safe_deepc_gym.control.deepc.predictor import AffinePredictor
from safe_deepc_gym.control.diagnostics import all_finite

__all__ = ["Certificate", "SolutionCertifier", "certify_solution"]


@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify_solution`.

    Attributes
    ----------
    ok : bool
        Every test passed.
    reason : str or None
        The first failed test (``"not_finite"``, ``"shape"``, ``"beta_range"``, ``"input_set"``,
        ``"output_set"``, ``"terminal"``), ``None`` if ``ok``.
    violation : float
        The largest violation found (physical units; 0 if ``ok``).
    inputs, outputs : ndarray or None
        The predicted sequences ``u_{0..N-1|t}`` and ``y_{1..N|t}`` (position components).
    betas : ndarray or None
        The tightest monotone contraction factors (``N + 1``).
    """

    ok: bool
    reason: str | None
    violation: float
    inputs: FloatArray | None = None
    outputs: FloatArray | None = None
    betas: FloatArray | None = None


class SolutionCertifier:
    """The tests of :func:`certify_solution` for every safe set, as one precomputed matrix each.

    For set ``j`` the rows of ``M_j [theta; x] - b_j <= tol`` are, in this order, the range
    ``-beta_N <= 0``, ``beta_N - 1 <= 0``, the input set ``(I_N kron F_u)(Au_theta theta +
    Au_omega omega) <= 1_N kron f_u``, the outputs ``y_{1..N-1|t}`` in the set and the terminal
    contraction, all composed from the predictor maps at construction (module docstring).

    Parameters
    ----------
    pred : AffinePredictor
        The predictor of the constrained (position) outputs.
    sets : sequence of SetRows
        The sets' rows (``F``, ``h``, ``d``, ``Fyr``; the solver's ``C`` is not used).
    Fu, fu : ndarray
        ``U = {u : Fu u <= fu}`` (zero rows: unconstrained).
    tol : float
        Absolute tolerance of every inequality.
    """

    def __init__(self, pred: AffinePredictor, sets: Sequence[SetRows], Fu: FloatArray,  # noqa: N803
                 fu: FloatArray, tol: float) -> None:
        self.pred, self.sets, self.tol = pred, list(sets), float(tol)
        N, no = pred.N, pred.n_omega
        nt = self.n_theta = int(pred.Au_theta.shape[1])
        self.n_omega = no
        npos = pred.Ay_theta.shape[0] // N
        At, Aw = pred.Ay_theta, pred.Ay_omega
        Fub = np.kron(np.eye(N), Fu)
        rng = np.zeros((2, nt + no + 1))
        rng[0, -1], rng[1, -1] = -1.0, 1.0
        Mu = np.hstack([Fub @ pred.Au_theta, Fub @ pred.Au_omega, np.zeros((Fub.shape[0], 1))])
        self._z = np.empty(nt + no + 1)
        self._M: list[FloatArray] = []
        self._b: list[FloatArray] = []
        self._segments: list[tuple[tuple[str, slice], ...]] = []
        k = (N - 1) * npos
        for rows in self.sets:
            F, nf = rows.F, rows.F.shape[0]
            Fb = np.kron(np.eye(N - 1), F)
            Mo = np.hstack([Fb @ At[:k], Fb @ Aw[:k], np.zeros((Fb.shape[0], 1))])
            Mt = np.hstack([F @ At[k:], F @ Aw[k:], -rows.d[:, None]])
            self._M.append(np.ascontiguousarray(np.vstack([rng, Mu, Mo, Mt])))
            self._b.append(np.concatenate([[0.0, 1.0], np.tile(fu, N), np.tile(rows.h, N - 1),
                                           rows.Fyr]))
            a = 2 + Mu.shape[0]
            b, c = a + Mo.shape[0], a + Mo.shape[0] + nf
            self._segments.append(tuple(
                (name, sl) for name, sl in (("beta_range", slice(0, 2)),
                                            ("input_set", slice(2, a)),
                                            ("output_set", slice(a, b)),
                                            ("terminal", slice(b, c))) if sl.stop > sl.start))

    def inputs_ok(self, j: int, x: FloatArray | None, theta: FloatArray, *,
                  finite: bool = False) -> tuple[str | None, float, FloatArray | None]:
        """The tests of :meth:`check` without the diagnostics (the tracker's hot path).

        ``finite=True``: ``x`` is known to be finite (it passed a solver's KKT check,
        ``QPSolution.kkt_certified``), the test is not repeated.

        Returns
        -------
        (reason, violation, inputs)
            ``reason`` is ``None`` when every test passed; ``inputs`` are the predicted inputs
            ``u_{0..N-1|t}`` (N, n_u) (``None`` for a vector of the wrong shape). The outputs
            are not formed: their tests are rows of the set's matrix, and a finite ``theta``
            and ``x`` give finite outputs (:meth:`outputs` forms them on demand).
        """
        no = self.n_omega
        if x is None or x.shape != (no + 1,):
            return "shape", float("inf"), None
        if not (finite or all_finite(x)):
            return "not_finite", float("inf"), None
        pred = self.pred
        uflat = pred.Au_theta.dot(theta) + pred.Au_omega.dot(x[:no])  # = @, cheaper
        useq = uflat.reshape(pred.N, pred.n_u)
        z = self._z
        z[: self.n_theta] = theta
        z[self.n_theta:] = x
        v = self._M[j].dot(z)
        v -= self._b[j]
        if not (v.item(v.argmax()) <= self.tol and math.isfinite(uflat.dot(uflat))):  # v.max()
            if not np.all(np.isfinite(useq)):
                return "not_finite", float("inf"), useq
            for reason, sl in self._segments[j]:
                val = float(v[sl].max())
                if not val <= self.tol:  # NaN fails too
                    return reason, val, useq
        return None, 0.0, useq

    def outputs(self, x: FloatArray, theta: FloatArray) -> FloatArray:
        """The predicted positions ``y_{1..N|t}`` (N, n_pos) of ``x = [omega; beta_N]``."""
        pred = self.pred
        y = pred.Ay_theta.dot(theta) + pred.Ay_omega.dot(x[: self.n_omega])
        return y.reshape(pred.N, -1)

    def betas(self, j: int, x: FloatArray, theta: FloatArray, p: FloatArray,
              yseq: FloatArray | None = None) -> FloatArray:
        """The tightest monotone contraction factors (``N + 1``) of ``x`` in set ``j``."""
        y = self.outputs(x, theta) if yseq is None else yseq
        return beta_chain(self.sets[j], y, float(x[self.n_omega]), p)

    def check(self, j: int, x: FloatArray | None, theta: FloatArray,
              p: FloatArray) -> Certificate:
        """Check ``x = [omega; beta_N]`` for set ``j`` (as :func:`certify_solution`).

        Parameters
        ----------
        j : int
            Index of the active set in ``sets``.
        x : ndarray (n_omega + 1,) or None
            The solver's vector.
        theta : ndarray (n_theta,)
            The initial trajectory of the step (finite).
        p : ndarray
            The measured position ``y_t`` (for the diagnostics' ``beta_0``).

        Returns
        -------
        Certificate
        """
        reason, viol, useq = self.inputs_ok(j, x, theta)
        if useq is None or x is None:
            return Certificate(False, reason, viol)
        yseq = self.outputs(x, theta)
        if not np.all(np.isfinite(yseq)):  # the first test of certify_solution
            reason, viol = "not_finite", float("inf")
        if reason is not None:
            return Certificate(False, reason, viol, useq, yseq)
        return Certificate(True, None, 0.0, useq, yseq, self.betas(j, x, theta, p, yseq))


def certify_solution(x: FloatArray | None, theta: FloatArray, pred: AffinePredictor,
                     rows: SetRows, Fu: FloatArray, fu: FloatArray, p: FloatArray,  # noqa: N803
                     tol: float) -> Certificate:
    """Check ``x = [omega; beta_N]`` against (11)/(12) for the active set ``rows`` (module doc).

    A one-off :class:`SolutionCertifier` (a loop builds one and calls its ``check``).

    Parameters
    ----------
    x : ndarray (n_omega + 1,) or None
        The solver's vector.
    theta : ndarray
        The initial trajectory of the step.
    pred : AffinePredictor
        The predictor of the constrained (position) outputs.
    rows : SetRows
        The active set's rows (``F``, ``h``, ``yr``, ``d``).
    Fu, fu : ndarray
        ``U = {u : Fu u <= fu}`` (zero rows: unconstrained).
    p : ndarray
        The measured position ``y_t`` (for the diagnostics' ``beta_0``).
    tol : float
        Absolute tolerance of every inequality.

    Returns
    -------
    Certificate
    """
    return SolutionCertifier(pred, [rows], Fu, fu, tol).check(0, x, theta, p)
