"""What the safe-set tracker reads from its plan, data and configuration (validated once).

A plan is a sequence of safe sets ``Y_0, ..., Y_{M-1}`` (polytopes ``{p : F p <= h}`` in the
position components ``output_indices`` of the output; the last is the target) and the references
``y_r,i in Y_i ∩ Y_{i+1}`` (``i < M - 1``); the target's reference is its centre (``.center``
or its Chebyshev centre). :func:`resolve_setup` also reads the input set ``U``, the stop input
and the weights of Remark 5.2 (``Q``, ``R``, ``u_ref``) and of the other outputs
(``Q_other``), checking every shape against the data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.config import TrackerConfig, TrackerConfigError
from safe_deepc_gym.control.weights import psd_weight
from safe_deepc_gym.geometry import as_halfspaces, chebyshev_ball

__all__ = ["TrackingSetup", "resolve_setup"]


@dataclass(frozen=True)
class TrackingSetup:
    """Validated plan, input set and weights (see :func:`resolve_setup`)."""

    sets: list[tuple[FloatArray, FloatArray]]
    references: FloatArray
    output_indices: tuple[int, ...]
    Fu: FloatArray
    fu: FloatArray
    stop_input: FloatArray
    u_ref: FloatArray
    Q: FloatArray
    R: FloatArray
    other_outputs: tuple[int, ...]
    Q_other: FloatArray
    y_other_ref: FloatArray

    @property
    def n_pos(self) -> int:
        """Dimension of the sets."""
        return int(self.sets[0][0].shape[1])


def _target_center(poly: Any, A: FloatArray, b: FloatArray) -> FloatArray:  # noqa: N803
    c = getattr(poly, "center", None)
    if c is not None:
        return np.asarray(c, dtype=np.float64).ravel()
    ball = chebyshev_ball(A, b, row_norms=np.linalg.norm(A, axis=1), nonnegative=True)
    if ball is None:
        raise TrackerConfigError("cannot compute the centre of the target set (empty?)")
    return ball[0]


def _other_outputs(Q_other: ArrayLike | float | None, other: Any, y_other_ref: ArrayLike | None,
                   n_y: int, oi: tuple[int, ...]
                   ) -> tuple[tuple[int, ...], FloatArray, FloatArray]:  # noqa: N803
    """Validate the ``Q_other`` term (weights on the non-position output components)."""
    oo = (tuple(c for c in range(n_y) if c not in oi) if other is None
          else tuple(int(c) for c in other))
    if any(not 0 <= c < n_y for c in oo) or len(set(oo)) != len(oo) or set(oo) & set(oi):
        raise TrackerConfigError(
            f"other_outputs {oo} must be distinct output indices in [0, {n_y}) that are "
            f"not position components {oi}"
        )
    if Q_other is None:
        return (), np.zeros((0, 0)), np.zeros(0)
    if not oo:
        raise TrackerConfigError(
            "Q_other is given but there are no other output components (every output is a "
            "position component): drop Q_other or pass other_outputs"
        )
    if not np.all(np.isfinite(np.asarray(Q_other, dtype=np.float64))):
        raise TrackerConfigError(f"Q_other must be finite, got {Q_other}")
    Qo = psd_weight(Q_other, len(oo), "Q_other", TrackerConfigError)
    ref = (np.zeros(len(oo)) if y_other_ref is None
           else np.asarray(y_other_ref, dtype=np.float64).ravel())
    if ref.shape != (len(oo),) or not np.all(np.isfinite(ref)):
        raise TrackerConfigError(
            f"y_other_ref must be {len(oo)} finite values (one per other output), got shape "
            f"{ref.shape}"
        )
    return oo, Qo, ref


def resolve_setup(config: TrackerConfig, plan: Any, n_u: int, n_y: int) -> TrackingSetup:
    """Read and check the plan, the input set and the weights against the data sizes.

    Parameters
    ----------
    config : TrackerConfig
    plan : object
        ``plan.sets`` (polytopes with ``.A``, ``.b`` or ``(A, b)`` tuples, the last the target)
        and ``plan.references`` (array (n_sets - 1, n_pos)).
    n_u, n_y : int
        Input and output sizes of the data.

    Raises
    ------
    TrackerConfigError
        Naming the inconsistent item (sets, references, indices, input set, weights).
    """
    sets_in = list(getattr(plan, "sets", []) or [])
    if not sets_in:
        raise TrackerConfigError("plan.sets is empty: need at least the target set")
    sets = [as_halfspaces(s, f"plan.sets[{i}]", TrackerConfigError) for i, s in enumerate(sets_in)]
    n_pos = sets[0][0].shape[1]
    if any(A.shape[1] != n_pos for A, _ in sets):
        raise TrackerConfigError(
            f"all sets must have the same dimension, got {[A.shape[1] for A, _ in sets]}"
        )
    refs = np.asarray(getattr(plan, "references", np.zeros((0, n_pos))), dtype=np.float64)
    refs = refs.reshape(-1, n_pos) if refs.size else np.zeros((0, n_pos))
    if refs.shape[0] != len(sets) - 1:
        raise TrackerConfigError(
            f"plan.references has {refs.shape[0]} rows, expected n_sets - 1 = {len(sets) - 1}"
        )
    references = np.vstack([refs, _target_center(sets_in[-1], *sets[-1])[None]])
    oi = (tuple(range(n_pos)) if config.output_indices is None
          else tuple(int(i) for i in config.output_indices))
    if len(oi) != n_pos or any(not 0 <= i < n_y for i in oi):
        raise TrackerConfigError(
            f"output_indices {oi} must name {n_pos} components of the {n_y} outputs "
            "(the set dimension)"
        )
    for i, (A, b) in enumerate(sets):
        if np.any(A @ references[i] > b + 1e-9):
            raise TrackerConfigError(
                f"reference {references[i]} of set {i} is not in that set: the plan's "
                "references must lie in their sets (intersection with the next one)"
            )
    if config.input_set is not None:
        Fu, fu = as_halfspaces(config.input_set, "input_set", TrackerConfigError)
        if Fu.shape[1] != n_u:
            raise TrackerConfigError(
                f"input_set has dimension {Fu.shape[1]}, data have n_u={n_u}"
            )
    else:
        Fu, fu = np.zeros((0, n_u)), np.zeros(0)
    stop = (np.zeros(n_u) if config.stop_input is None
            else np.asarray(config.stop_input, dtype=np.float64).ravel())
    if stop.shape != (n_u,):
        raise TrackerConfigError(f"stop_input must have shape ({n_u},)")
    if np.any(Fu @ stop > fu + 1e-9):
        raise TrackerConfigError(
            f"stop_input {stop} is not in the input set U: choose an input in U"
        )
    u_ref = (np.zeros(n_u) if config.u_ref is None
             else np.asarray(config.u_ref, dtype=np.float64).ravel())
    Q = psd_weight(config.Q, n_pos, "Q", TrackerConfigError)  # noqa: N806
    R = psd_weight(config.R, n_u, "R", TrackerConfigError)  # noqa: N806
    oo, Qo, yo = _other_outputs(config.Q_other, config.other_outputs, config.y_other_ref, n_y, oi)
    return TrackingSetup(sets=sets, references=references, output_indices=oi, Fu=Fu, fu=fu,
                         stop_input=stop, u_ref=u_ref, Q=Q, R=R, other_outputs=oo, Q_other=Qo,
                         y_other_ref=yo)
