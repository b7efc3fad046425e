"""Tightening of the planned safe sets (output margin) and the final approach of the tracker.

With ``output_margin = m > 0`` every set but the target is shrunk to
``{y : F y <= h - m_i ||F_row||}`` with ``m_i = min(m, 0.45 r_i)`` (``r_i`` its Chebyshev radius:
a thin set keeps some interior), except along facets whose outside (up to the margin) lies in a
neighbouring set (:func:`uncovered_facets`): crossing those enters another safe set. The
references move to the Chebyshev centres of the tightened intersections ``Y_i ∩ Y_{i+1}`` (the
deepest points of the overlap, where Algorithm 4 switches; for the last pair the intersection with
the target). If a tightened intersection is empty, the margins of both sets are halved until it is
not (at worst back to the plan's sets and references). The target is never tightened.

Final approach: the set before the target is contracted onto the target's centre (its reference
becomes that centre), and while the (small) target is active the QP uses the constraints of the
larger, safe set before it, so a tiny target never makes (11)/(12) infeasible under noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.geometry import chebyshev_ball

__all__ = ["TightenedSets", "tighten_sets", "uncovered_facets"]

HalfSpaces = tuple[FloatArray, FloatArray]


@dataclass(frozen=True)
class TightenedSets:
    """Result of :func:`tighten_sets`.

    Attributes
    ----------
    margins : ndarray (n_sets,)
        Margin applied to each set (0 for the target).
    facet_weights : list of ndarray
        Per set, 1 for a tightened facet and 0 for a covered one.
    references : ndarray (n_sets, n_pos)
        References (moved to the tightened intersections; the last is the target's centre).
    switch_sets : list of (F, h)
        Tightened sets, for the membership tests of the switching.
    qp_sets : list of (F, h)
        Sets of the QP (the target replaced by the set before it with the final approach).
    qp_references : ndarray (n_sets, n_pos)
        References of the QP (the one before the target moved onto the target's centre with
        the final approach).
    final_approach_active : bool
        Whether the final approach applies (the target's centre lies in the set before it).
    """

    margins: FloatArray
    facet_weights: list[FloatArray]
    references: FloatArray
    switch_sets: list[HalfSpaces]
    qp_sets: list[HalfSpaces]
    qp_references: FloatArray
    final_approach_active: bool


def _radius(F: FloatArray, h: FloatArray) -> tuple[FloatArray | None, float]:  # noqa: N803
    ball = chebyshev_ball(F, h, row_norms=np.linalg.norm(F, axis=1))
    return (None, -np.inf) if ball is None else ball


def tighten_sets(sets: Sequence[HalfSpaces], references: FloatArray, output_margin: float,
                 final_approach: bool) -> TightenedSets:
    """Tighten ``sets`` by ``output_margin`` and apply the final approach (module docstring).

    Parameters
    ----------
    sets : sequence of (F, h)
        The plan's sets, the last the target.
    references : ndarray (n_sets, n_pos)
        The plan's references and the target's centre last.
    output_margin : float
        Margin in output units (0: off).
    final_approach : bool
        Apply the final approach.

    Returns
    -------
    TightenedSets
    """
    n = len(sets)
    margins = np.zeros(n)
    norms_all = []
    for F, _h in sets:
        nr = np.linalg.norm(F, axis=1)
        norms_all.append(np.where(nr > 0, nr, 1.0))
    facet_weights = [np.ones(F.shape[0]) for F, _ in sets]
    refs_out = references
    if output_margin > 0.0 and n >= 2:
        for i in range(n - 1):
            F, h = sets[i]
            r_i = _radius(F, h)[1]
            margins[i] = max(0.0, min(output_margin, 0.45 * r_i))
            facet_weights[i] = uncovered_facets(sets, i, margins[i])
        refs = references.copy()
        wts = facet_weights
        for i in range(n - 1):
            for _ in range(30):
                Fa, ha = sets[i]
                Fb, hb = sets[i + 1]
                A = np.vstack([Fa, Fb])
                b = np.concatenate([ha - margins[i] * wts[i] * norms_all[i],
                                    hb - margins[i + 1] * wts[i + 1] * norms_all[i + 1]])
                c, r = _radius(A, b)
                if c is not None and r > 1e-9:
                    refs[i] = c
                    break
                margins[i] *= 0.5
                margins[i + 1] *= 0.5
                if margins[i] < 1e-6 and margins[i + 1] < 1e-6:
                    margins[i] = margins[i + 1] = 0.0
                    refs[i] = references[i]
                    break
        refs_out = refs
    qsets = [(F, h - margins[i] * facet_weights[i] * norms_all[i])
             for i, (F, h) in enumerate(sets)]
    qp_sets = list(qsets)
    qp_references = refs_out.copy()
    c = refs_out[-1]
    active = False
    if final_approach and n >= 2:
        Fp, hp = qsets[n - 2]
        if np.all(Fp @ c <= hp - 1e-12):
            active = True
            qp_references[n - 2] = c
            qp_sets[n - 1] = (Fp, hp)
    return TightenedSets(margins=margins, facet_weights=facet_weights, references=refs_out,
                         switch_sets=qsets, qp_sets=qp_sets, qp_references=qp_references,
                         final_approach_active=active)


def uncovered_facets(sets: Sequence[HalfSpaces], i: int, m: float) -> FloatArray:
    """1 for each facet of set ``i`` to tighten, 0 if its outside lies in a neighbour.

    A facet is covered when all its vertices, pushed outwards by ``m`` along the facet
    normal, lie in set ``i - 1`` or all in set ``i + 1`` (convexity makes this sufficient).
    """
    F, h = sets[i]
    w = np.ones(F.shape[0])
    if m <= 0.0:
        return w
    try:
        from safe_deepc_gym.geometry import Polytope

        V = Polytope(F, h).vertices()
    except Exception:  # noqa: BLE001 - no vertices (unbounded/degenerate): tighten all
        return w
    norms = np.linalg.norm(F, axis=1)
    nbrs = [sets[k] for k in (i - 1, i + 1) if 0 <= k < len(sets)]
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
