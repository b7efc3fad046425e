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

The tracker applies a solution only when the check passes; otherwise the step is a counted
fallback with status ``"rejected"`` and the failed test in ``StepDiagnostics.certificate``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.contraction import SetRows, beta_chain
from safe_deepc_gym.control.deepc.predictor import AffinePredictor

__all__ = ["Certificate", "certify_solution"]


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


def certify_solution(x: FloatArray | None, theta: FloatArray, pred: AffinePredictor,
                     rows: SetRows, Fu: FloatArray, fu: FloatArray, p: FloatArray,  # noqa: N803
                     tol: float) -> Certificate:
    """Check ``x = [omega; beta_N]`` against (11)/(12) for the active set ``rows`` (module doc).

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
    no = pred.n_omega
    if x is None or x.shape != (no + 1,):
        return Certificate(False, "shape", float("inf"))
    if not np.all(np.isfinite(x)):
        return Certificate(False, "not_finite", float("inf"))
    beta_n = float(x[no])
    useq, yseq = pred.predict(theta, x[:no])
    if not (np.all(np.isfinite(useq)) and np.all(np.isfinite(yseq))):
        return Certificate(False, "not_finite", float("inf"), useq, yseq)
    tests: list[tuple[str, float]] = [("beta_range", max(-beta_n, beta_n - 1.0))]
    if Fu.shape[0]:
        tests.append(("input_set", float(np.max(useq @ Fu.T - fu))))
    F, h = rows.F, rows.h
    if yseq.shape[0] > 1:
        tests.append(("output_set", float(np.max(yseq[:-1] @ F.T - h))))
    tests.append(("terminal", float(np.max(F @ yseq[-1] - rows.Fyr - beta_n * rows.d))))
    for reason, v in tests:
        if not v <= tol:  # NaN fails too
            return Certificate(False, reason, v, useq, yseq)
    betas = beta_chain(rows, yseq, beta_n, p)
    return Certificate(True, None, 0.0, useq, yseq, betas)
