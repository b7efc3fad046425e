"""The compiled segment-to-box distance: the same bits as numpy's broadcast form."""

from __future__ import annotations

import numpy as np

from safe_deepc_gym.geometry.distance import segment_box_dist, segment_box_dist_pairs
from safe_deepc_gym.geometry.segment_box import segments_clear_boxes


def _numpy_form(p: np.ndarray, dv: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The broadcast form the kernel replaced (``geometry/distance.py`` before), as written."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t_lo = (lo - p) / dv
        t_hi = (hi - p) / dv
    bps = np.concatenate([t_lo, t_hi], axis=-1)
    bps = np.where(np.isfinite(bps), np.clip(bps, 0.0, 1.0), 0.0)
    edge = bps.shape[:-1] + (1,)
    ts = np.sort(np.concatenate([np.zeros(edge), bps, np.ones(edge)], axis=-1), axis=-1)
    a0, a1 = ts[..., :-1], ts[..., 1:]
    mid = 0.5 * (a0 + a1)
    pq, dq, loq, hiq = p[..., None, :], dv[..., None, :], lo[..., None, :], hi[..., None, :]
    x_mid = pq + mid[..., None] * dq
    below, above = x_mid < loq, x_mid > hiq
    al = np.where(below, loq - pq, np.where(above, pq - hiq, 0.0))
    be = np.where(below, -dq, np.where(above, dq, 0.0))
    S, Bc = np.sum(be * be, axis=-1), np.sum(al * be, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_star = np.clip(np.where(S > 0, -Bc / S, a0), a0, a1)
    x = pq + t_star[..., None] * dq
    gap = np.maximum(np.maximum(loq - x, x - hiq), 0.0)
    return np.sqrt(np.sum(gap * gap, axis=-1).min(axis=-1))


def _case(rng: np.random.Generator, k: int, m: int, dim: int):
    P0 = rng.choice([0.0, 0.5, 1.0, 2.0], (k, dim)) + rng.normal(0, 0.7, (k, dim))
    P1 = P0 + rng.normal(0, 1.0, (k, dim)) * (rng.random((k, dim)) < 0.8)  # axis-parallel too
    P1[::7] = P0[::7]  # degenerate segments
    lo = rng.choice([0.0, 0.5, 1.0], (m, dim)) + rng.normal(0, 0.5, (m, dim))
    hi = lo + rng.uniform(0.0, 1.0, (m, dim))
    return P0, P1, lo, hi


def test_distances_are_the_numpy_forms_bit_for_bit() -> None:
    rng = np.random.default_rng(11)
    for dim in (2, 3):
        for _ in range(20):
            P0, P1, lo, hi = _case(rng, 40, 9, dim)
            want = _numpy_form(P0[:, None, :], (P1 - P0)[:, None, :], lo[None], hi[None])
            assert segment_box_dist(P0, P1, lo, hi).tobytes() == want.tobytes()
            j = rng.integers(0, 9, 40)
            want_p = _numpy_form(P0, P1 - P0, lo[j], hi[j])
            assert segment_box_dist_pairs(P0, P1, lo[j], hi[j]).tobytes() == want_p.tobytes()


def test_segments_clear_is_the_plain_threshold_test() -> None:
    rng = np.random.default_rng(12)
    for dim in (2, 3):
        for _ in range(20):
            P0, P1, lo, hi = _case(rng, 40, 9, dim)
            d = _numpy_form(P0[:, None, :], (P1 - P0)[:, None, :], lo[None], hi[None])
            thr = d.min(axis=1) + rng.choice([-1e-12, 0.0, 1e-12, 0.3, -0.3], 40)
            out = np.ones(40, dtype=bool)
            segments_clear_boxes(P0, P1, lo, hi, thr, 1e-9, out)
            np.testing.assert_array_equal(out, (d > thr[:, None]).all(axis=1))
