"""The shield's noise level and margin, read from its data rather than from the env.

The filter's sets keep ``d_min + margin`` from the obstacles. The margin has to cover the
measurement error of the current output ``y_t`` and the error of the N-step prediction, so it
scales with the noise. The noise level is **estimated from the recorded trajectory**, the way
:mod:`~safe_deepc_gym.control.validation` tightens the tracker. The env's
``measurement_noise_std`` is never read, so an env that does not declare its noise is covered
too.

* :func:`noise_from_data` predicts, with the filter's fitted predictor, every window of a
  **held-out trajectory**: a second recording through the env, with its own seed. It predicts
  each window's N future positions from the window's past and its recorded inputs. The noise
  level ``sigma`` is the largest per-step RMS of the position error, per position component.
  Against the measured future outputs this error contains the measurement noise once plus the
  prediction error, so ``sigma`` is at least the per-axis measurement noise. A held-out record
  is used rather than folds of the fitting data. The default 200 samples are often cut into
  short experiments by collisions, and folds of those leave too little to fit on. Data given by
  the user are cross-validated on themselves (:func:`noise_from_folds`).
* :func:`data_margin` is ``1 mm + 5 sigma``: 1 mm for the solver tolerances, ``3 sigma`` for the
  measurement error of ``y_t``, ``2 sigma`` for the prediction error. This is the rule the filter
  used with the *declared* noise (docs/filter.md). Below :data:`NOISE_FLOOR` the data are treated
  as exact (1 mm).
* Data length: when ``T_data`` is not given, the filter collects the persistently exciting
  default first. When the data show noise (``sigma > NOISE_FLOOR``), it collects
  :data:`~safe_deepc_gym.wrappers.filter_env.T_DATA_NOISY` samples instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from safe_deepc_gym.control.deepc import AffineDeePC
from safe_deepc_gym.control.validation import (
    Candidate,
    fold_windows,
    prediction_errors,
    predictor_errors,
)
from safe_deepc_gym.data.iodata import DataError, IOData

__all__ = ["HARD_FLOOR", "NOISE_FLOOR", "VAL_SEED", "data_margin", "noise_from_data",
           "noise_from_folds"]

#: A held-out error (per axis, m) below this is numerical: the data are treated as exact.
NOISE_FLOOR = 1e-5
#: The margin on exact data (m): the solver tolerances.
HARD_FLOOR = 1e-3
#: Offset of the held-out recording's seed from the data seed.
VAL_SEED = 7919


def noise_from_data(aff: AffineDeePC, held_out: IOData, T_ini: int, N: int,  # noqa: N803
                    output_indices: Sequence[int]) -> float:
    """Per-axis noise level (m) of the positions, from held-out N-step prediction errors.

    Parameters
    ----------
    aff : AffineDeePC
        The filter's fitted predictor of the positions.
    held_out : IOData
        A trajectory ``aff`` was not fitted on.
    T_ini, N : int
        The filter's horizons.
    output_indices : sequence of int
        The position components.

    Returns
    -------
    float
        ``max_k RMS_k / sqrt(n_pos)``: the RMS over the held-out windows of step ``k``'s
        position error norm, per position component. ``inf`` when ``held_out`` has no
        window of ``T_ini + N + 1`` samples.
    """
    return _per_axis(predictor_errors(aff, held_out, T_ini, N, output_indices),
                     len(output_indices))


def noise_from_folds(data: IOData, T_ini: int, N: int, output_indices: Sequence[int],  # noqa: N803
                     *, rank: int | None, robust: bool, lambda_sigma: float,
                     folds: int = 5) -> float:
    """:func:`noise_from_data` by ``folds``-fold held-out validation on ``data`` themselves.

    The filter's predictor (same ``rank``, OPT/ROPT form and ``lambda_sigma``) is fitted on
    the other folds and predicts each fold's windows. Returns ``inf`` when the data are too
    short (or too fragmented) to be split.
    """
    cand = Candidate(lambda_g=0.0, lambda_sigma=float(lambda_sigma), rank=rank)
    depth = int(T_ini) + int(N) + 1
    need = int(rank) if rank is not None else data.n_u * depth
    try:
        for train, _held in fold_windows(data, T_ini, N, folds):
            cols = sum(max(0, n - depth + 1) for n in train.lengths)
            if cols < need:  # a fold too small to fit the model on: no estimate
                return math.inf
        err = prediction_errors(data, T_ini, N, output_indices, [cand], robust=robust,
                                predictor="deepc", folds=folds)[0]
    except (DataError, np.linalg.LinAlgError, ValueError):
        return math.inf
    return _per_axis(err, len(output_indices))


def _per_axis(err: np.ndarray, n_pos: int) -> float:
    if err.size == 0 or not np.all(np.isfinite(err)):
        return math.inf
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    return float(np.max(rms)) / math.sqrt(n_pos)


def data_margin(sigma: float) -> float:
    """The safe-set margin (m) for a noise level ``sigma``: ``1 mm + 5 sigma`` (module doc)."""
    if not math.isfinite(sigma):
        raise ValueError(
            f"the noise level must be finite, got {sigma}; give the filter margin=... or more "
            "data (T_data=...)")
    return HARD_FLOOR + (5.0 * sigma if sigma > NOISE_FLOOR else 0.0)
