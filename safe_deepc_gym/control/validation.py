"""Data-driven choices of the tracker: validated predictor settings and the set tightening.

Everything here is computed from one recorded input-output trajectory, without a model and
without knowing the noise level:

* **Held-out prediction errors** (:func:`prediction_errors`). The trajectory's windows
  ``(u_ini, y_ini, u_{0..N-1}, y_{1..N})`` (``output_shift=1`` indexing) are split into ``K``
  contiguous folds. For each fold the behavioural model is fitted on the other samples (the
  held-out block is cut out, the remaining pieces are the experiments of a mosaic Hankel
  matrix) and predicts each held-out window's ``N`` future positions from its ``T_ini`` past
  and its recorded inputs. For ``predictor="least_squares"`` the prediction is the
  least-squares one; for ``"deepc"`` it is the output of the minimum-regularisation solution
  (``min lambda_g ||g||^2 + lambda_sigma ||sigma||^2`` subject to the recorded inputs), i.e.
  what (11)/(12) predict for those inputs. The error of step ``k`` is the Euclidean norm of
  the position error.
* **Regularisation and rank by validation** (:func:`select_by_validation`): a coordinate
  search (rank, then ``lambda_g``, then ``lambda_sigma``, :func:`candidate_grid`) starting at
  the profile's values keeps the candidate with the smallest mean squared held-out error.
* **Tightening** (:class:`ValidationResult`): the per-step ``quantile`` (default 0.95) of the
  held-out errors of the chosen candidate; the tracker's scalar ``output_margin`` is its
  maximum over the horizon (the tracker tightens every predicted step alike).
* **Data length** (:func:`choose_data_length`): while the margin exceeds ``max_margin_fraction``
  (0.45, the largest share of a set's Chebyshev radius the tracker's tightening honours) of
  the safe sets' size, the data length is doubled (new data collected), until the
  margin stops improving (by less than 10 %) or ``T_max`` is reached. With outputs besides the
  positions (the quadcopter's attitudes and rates), the doubling also goes on while their
  held-out error (``full_score``, each output scaled by its spread) is above
  :data:`FULL_SCORE_FLOOR` and still falls by 10 % per doubling: the stabilisation
  of the robot lives in those outputs, and a position-only margin misses it.

The rule and measured numbers are in ``docs/self_configuring.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.deepc import AffineDeePC, BehavioralModel
from safe_deepc_gym.data.iodata import DataError, IOData

__all__ = [
    "FULL_SCORE_FLOOR",
    "Candidate",
    "ValidationResult",
    "candidate_grid",
    "choose_data_length",
    "fold_windows",
    "prediction_errors",
    "predictor_errors",
    "select_by_validation",
]


@dataclass(frozen=True)
class Candidate:
    """Predictor settings compared by validation."""

    lambda_g: float
    lambda_sigma: float
    rank: int | None


@dataclass
class ValidationResult:
    """Outcome of :func:`select_by_validation` (and :func:`choose_data_length`).

    Attributes
    ----------
    best : Candidate
        The chosen settings.
    errors : ndarray (n_windows, N)
        Held-out position errors of ``best`` (m), per window and horizon step.
    quantile : float
        Quantile level of the tightening.
    step_margins : ndarray (N,)
        Per-step ``quantile`` of ``errors``.
    margin : float
        ``max(step_margins)``: the tracker's ``output_margin``.
    scores : list of (Candidate, float)
        Mean squared held-out error of every candidate.
    T : int
        Data length used.
    T_history : list of dict
        ``T``, ``margin``, ``score`` of every data length tried.
    full_score : float
        RMS held-out error of all outputs of ``best``, each divided by its standard deviation
        in the data (``select_by_validation(score_all=True)`` when there are outputs besides
        the positions, else ``nan``).
    """

    best: Candidate
    errors: FloatArray
    quantile: float
    step_margins: FloatArray
    margin: float
    scores: list[tuple[Candidate, float]]
    T: int = 0
    T_history: list[dict[str, float]] = field(default_factory=list)
    full_score: float = float("nan")

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary (the tracker's ``autoconf`` report)."""
        return {
            "T": self.T, "lambda_g": self.best.lambda_g, "lambda_sigma": self.best.lambda_sigma,
            "rank": self.best.rank, "output_margin_m": round(self.margin, 5),
            "quantile": self.quantile,
            "step_margins_m": [round(float(m), 5) for m in self.step_margins],
            "validation_rmse_m": round(float(np.sqrt(np.mean(self.errors ** 2))), 5),
            "n_windows": int(self.errors.shape[0]), "n_candidates": len(self.scores),
            "full_output_score": (round(self.full_score, 6) if np.isfinite(self.full_score)
                                  else None),
            "T_history": self.T_history,
        }


def _windows(data: IOData, T_ini: int, N: int) -> FloatArray:  # noqa: N803
    """Global sample index ``t`` of every window ``[t - T_ini, t + N]`` inside one experiment."""
    ts: list[int] = []
    for s, (u, _y) in zip(data.starts, data.segments(), strict=True):
        n = len(u)
        ts.extend(s + t for t in range(T_ini, n - N))
    return np.array(ts, dtype=int)


def fold_windows(data: IOData, T_ini: int, N: int, folds: int  # noqa: N803
                 ) -> list[tuple[IOData, FloatArray]]:
    """The ``K`` folds: (training data without the held-out block, held-out window times).

    Raises
    ------
    DataError
        If the data have fewer than ``folds`` windows or a fold leaves no training piece.
    """
    ts = _windows(data, T_ini, N)
    if len(ts) < max(2, folds):
        raise DataError(
            f"validation needs at least {max(2, folds)} windows of {T_ini + N + 1} samples, the "
            f"data (T = {data.T}, experiments {data.lengths}) have {len(ts)}; collect more data"
        )
    L = T_ini + N + 1
    out = []
    bounds = np.array_split(np.arange(len(ts)), folds)
    ends = np.array(list(data.starts[1:]) + [data.T])
    for idx in bounds:
        held = ts[idx]
        lo, hi = int(held[0]) - T_ini, int(held[-1]) + N + 1  # samples of the held-out block
        pieces_u, pieces_y = [], []
        for s, e in zip(data.starts, ends, strict=True):
            for a, b in ((s, min(e, lo)), (max(s, hi), e)):
                if b - a >= L:
                    pieces_u.append(data.u[a:b])
                    pieces_y.append(data.y[a:b])
        if not pieces_u:
            raise DataError(f"fold [{lo}, {hi}) leaves no training data; use more folds")
        starts = np.cumsum([0] + [len(p) for p in pieces_u[:-1]])
        train = IOData(np.vstack(pieces_u), np.vstack(pieces_y), dt=data.dt,
                       starts=tuple(int(s) for s in starts))
        out.append((train, held))
    return out


def _predict(aff: AffineDeePC, theta: FloatArray, u_f: FloatArray,
             least_squares: bool) -> FloatArray:
    """Predicted selected outputs (n_w, N n_sel) for thetas (n_w, n_theta), inputs (n_w, N n_u)."""
    if least_squares:
        return theta @ aff.Ay_theta.T + u_f @ aff.Ay_omega.T
    A, H, Ht = aff.Au_omega, aff.H_omega, aff.H_theta
    n_om, n_c = A.shape[1], A.shape[0]
    K = np.block([[2.0 * H, A.T], [A, np.zeros((n_c, n_c))]])
    rhs = np.hstack([-2.0 * theta @ Ht.T, u_f - theta @ aff.Au_theta.T])
    sol = np.linalg.lstsq(K, rhs.T, rcond=1e-12)[0].T
    omega = sol[:, :n_om]
    return theta @ aff.Ay_theta.T + omega @ aff.Ay_omega.T


def _window_arrays(data: IOData, ts: FloatArray, T_ini: int, N: int,  # noqa: N803
                   comps: Sequence[int]) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``theta``, future inputs and measured future ``comps`` of the windows at times ``ts``."""
    theta = np.hstack([np.stack([data.u[t - T_ini:t].ravel() for t in ts]),
                       np.stack([data.y[t - T_ini + 1:t + 1].ravel() for t in ts])])
    u_f = np.stack([data.u[t:t + N].ravel() for t in ts])
    y_true = np.stack([data.y[t + 1:t + N + 1][:, list(comps)] for t in ts])
    return theta, u_f, y_true


def predictor_errors(aff: AffineDeePC, data: IOData, T_ini: int, N: int,  # noqa: N803
                     output_indices: Sequence[int], *, least_squares: bool = False
                     ) -> FloatArray:
    """Position errors (n_windows, N) of a fitted predictor on every window of ``data``.

    ``aff`` predicts the components ``output_indices``; ``data`` are held-out (not the data
    ``aff`` was fitted on). Each window's ``N`` future positions are predicted from its past
    ``T_ini`` samples and its recorded inputs (the prediction of (11)/(12) for those inputs).
    """
    pos = [int(i) for i in output_indices]
    ts = _windows(data, T_ini, N)
    if len(ts) == 0:
        return np.zeros((0, int(N)))
    theta, u_f, y_true = _window_arrays(data, ts, T_ini, N, pos)
    y_hat = _predict(aff, theta, u_f, least_squares).reshape(len(ts), N, len(pos))
    return np.asarray(np.linalg.norm(y_hat - y_true, axis=2), dtype=np.float64)


def prediction_errors(
    data: IOData, T_ini: int, N: int, output_indices: Sequence[int],  # noqa: N803
    candidates: Sequence[Candidate], *, robust: bool = True, predictor: str = "deepc",
    relative_outputs: bool = False, folds: int = 5,
    score_indices: Sequence[int] | None = None, score_scale: FloatArray | None = None,
) -> list[FloatArray]:
    """Held-out position errors (n_windows, N) of every candidate (module docstring).

    ``score_indices`` (default the positions ``output_indices``) are the output components
    whose error norm is returned, each error multiplied by ``score_scale`` (per component).
    """
    pos = [int(i) for i in output_indices]
    comps = pos if score_indices is None else [int(i) for i in score_indices]
    scale = np.ones(len(comps)) if score_scale is None else np.asarray(score_scale, float)
    n_u, n_y = data.n_u, data.n_y
    errs: list[list[FloatArray]] = [[] for _ in candidates]
    ls = predictor == "least_squares"
    for train, held in fold_windows(data, T_ini, N, folds):
        theta, u_f, y_true = _window_arrays(data, held, T_ini, N, comps)
        models: dict[int | None, BehavioralModel] = {}
        for j, c in enumerate(candidates):
            if c.rank not in models:
                models[c.rank] = BehavioralModel(
                    train, T_ini, N, check=False, rank=c.rank,
                    relative_outputs=pos if relative_outputs else None)
            aff = models[c.rank].parametrize(
                robust=robust, lambda_g=c.lambda_g, lambda_sigma=c.lambda_sigma,
                output_components=comps, predictor=predictor)  # type: ignore[arg-type]
            y_hat = _predict(aff, theta, u_f, ls).reshape(len(held), N, len(comps))
            errs[j].append(np.linalg.norm((y_hat - y_true) * scale, axis=2))
    del n_u, n_y
    return [np.vstack(e) for e in errs]


def candidate_grid(lambda_g: float, lambda_sigma: float, *, robust: bool, predictor: str,
                   n_u: int, n_y: int, T_ini: int, N: int  # noqa: N803
                   ) -> list[list[Candidate]]:
    """The validated grid as stages of a coordinate search, the profile's values first.

    Stage 1 the rank: the numerical rank (``None``) and ``n_u (T_ini + N) + k n_y`` for
    ``k = 1, 2, 4`` (an LTI system with ``n_x`` states has rank ``n_u (T_ini + N) + n_x``);
    stage 2 ``lambda_g`` x {1, 0.1, 10} and 0 (exact data predict exactly without it;
    ``{0, 1e-3}`` when it is 0); stage 3 ``lambda_sigma``
    x {1, 0.1, 10} (ROPT only). The least-squares predictor has no regularisation stages
    (its prediction does not depend on them). A stage's entries use ``None`` for "the value
    chosen by the previous stages".
    """
    ranks: list[int | None] = [None] + [n_u * (T_ini + N) + k * n_y for k in (1, 2, 4)]
    stages = [[Candidate(float(lambda_g), float(lambda_sigma), r) for r in ranks]]
    if predictor != "least_squares":
        lgs = [lambda_g * 0.1, lambda_g * 10.0, 0.0] if lambda_g > 0 else [1e-3]
        stages.append([Candidate(float(g), float("nan"), -1) for g in lgs])
        if robust:
            stages.append([Candidate(float("nan"), float(lambda_sigma * f), -1)
                           for f in (0.1, 10.0)])
    return stages


def _fill(c: Candidate, best: Candidate) -> Candidate:
    """Replace the ``nan`` / ``-1`` placeholders of a later stage by the best so far."""
    return Candidate(best.lambda_g if np.isnan(c.lambda_g) else c.lambda_g,
                     best.lambda_sigma if np.isnan(c.lambda_sigma) else c.lambda_sigma,
                     best.rank if c.rank == -1 else c.rank)


def select_by_validation(
    data: IOData, T_ini: int, N: int, output_indices: Sequence[int],  # noqa: N803
    stages: Sequence[Sequence[Candidate]], *, robust: bool = True, predictor: str = "deepc",
    relative_outputs: bool = False, folds: int = 5, quantile: float = 0.95,
    score_all: bool = False,
) -> ValidationResult:
    """Coordinate search over ``stages`` (:func:`candidate_grid`), the margin of the winner.

    In each stage the candidate of smallest mean squared held-out error is kept (ties: the
    incumbent); the errors of the final choice give the margin.
    """
    if not stages or not stages[0]:
        raise ValueError("select_by_validation needs at least one candidate")
    if not 0.0 < quantile < 1.0:
        raise ValueError(f"quantile must lie in (0, 1), got {quantile}")
    scores: list[tuple[Candidate, float]] = []
    best: Candidate | None = None
    best_err = np.zeros((0, int(N)))
    best_score = np.inf
    for stage in stages:
        cands = list(stage) if best is None else [_fill(c, best) for c in stage]
        errs = prediction_errors(data, T_ini, N, output_indices, cands, robust=robust,
                                 predictor=predictor, relative_outputs=relative_outputs,
                                 folds=folds)
        for c, e in zip(cands, errs, strict=True):
            sc = float(np.mean(e ** 2)) if np.all(np.isfinite(e)) else np.inf
            scores.append((c, sc))
            if best is None or sc < best_score:
                best, best_err, best_score = c, e, sc
    if best is None:  # unreachable: stages[0] is not empty
        raise ValueError("no candidate was validated")
    step = np.quantile(best_err, quantile, axis=0)
    full = float("nan")
    if score_all and data.n_y > len(output_indices):  # the non-position outputs too
        std = np.std(data.y, axis=0)
        e = prediction_errors(data, T_ini, N, output_indices, [best], robust=robust,
                              predictor=predictor, relative_outputs=relative_outputs,
                              folds=folds, score_indices=range(data.n_y),
                              score_scale=1.0 / np.where(std > 1e-12, std, 1.0))[0]
        full = float(np.sqrt(np.mean(e ** 2) / data.n_y)) if np.all(np.isfinite(e)) else np.inf
    return ValidationResult(best=best, errors=best_err, quantile=float(quantile),
                            step_margins=step, margin=float(np.max(step)), scores=scores,
                            T=data.T, full_score=full)


#: A full-output score (:attr:`ValidationResult.full_score`) below this is exact data.
FULL_SCORE_FLOOR = 1e-4


def _length_key(res: ValidationResult) -> float:
    """What a longer record must improve: the full-output score where there is one."""
    return res.full_score if np.isfinite(res.full_score) else res.margin


def choose_data_length(
    collect: Callable[[int], IOData], T0: int, validate: Callable[[IOData], ValidationResult],  # noqa: N803
    *, size: float, max_margin_fraction: float = 0.45, T_max: int = 4000,  # noqa: N803
) -> tuple[IOData, ValidationResult]:
    """Collect ``T0`` samples; double ``T`` while the margin is too large for the sets.

    Parameters
    ----------
    collect : callable ``T -> IOData``
    T0 : int
        First data length (the profile's).
    validate : callable ``IOData -> ValidationResult``
    size : float
        Size of the free space the margin is compared with (the median Chebyshev radius of
        the planned safe sets, m).
    max_margin_fraction : float
        Double ``T`` while ``margin > max_margin_fraction * size``.
    T_max : int
        Cap of the data length.

    Returns
    -------
    (IOData, ValidationResult)
        The data and validation of the best length tried (smallest margin).
    """
    T = int(T0)
    best: tuple[IOData, ValidationResult] | None = None
    history: list[dict[str, float]] = []
    while True:
        data = collect(T)
        res = validate(data)
        history.append({"T": T, "margin_m": round(res.margin, 5),
                        "score": float(np.mean(res.errors ** 2))}
                       | ({"full_output_score": round(res.full_score, 6)}
                          if np.isfinite(res.full_score) else {}))
        key = _length_key(res)
        improved = best is None or key < 0.9 * _length_key(best[1])
        if best is None or key < _length_key(best[1]):
            best = (data, res)
        need_more = res.margin > max_margin_fraction * size or res.full_score > FULL_SCORE_FLOOR
        if not improved or not need_more or 2 * T > T_max:
            break
        T *= 2
    data, res = best
    res.T, res.T_history = data.T, history
    return data, res
