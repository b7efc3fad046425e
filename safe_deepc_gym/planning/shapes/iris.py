"""IRIS-style safe sets: separating hyperplanes alternated with an inscribed ellipsoid.

A less conservative alternative to the paper's homothety (5) for Algorithm 2. From a seed
``y_s`` (clearance ``> d_min``) the region ``{y : A y <= b}`` is the workspace cut by one
hyperplane per obstacle: the obstacle's supporting hyperplane orthogonal to its closest point in
the metric of the current ellipsoid, shifted by ``d_min`` towards the seed (falling back to the
Euclidean closest point from the seed if the seed would be cut off). The ellipsoid, the Dikin
ellipsoid of the region's analytic center scaled until it touches a facet (a cheap stand-in for
the maximum-volume inscribed ellipsoid), only steers the hyperplanes: safety comes from the
shifted hyperplanes and is re-checked on the vertices of every obstacle.
"""

from __future__ import annotations

import numpy as np

from ..._typing import FloatArray
from ...geometry.distance import poly_dist
from ...geometry.sets import HSet
from .._errors import PlanningError
from ..scene_geometry import SceneGeometry

__all__ = ["IrisBuilder"]


def _chol_small(H: FloatArray) -> FloatArray:
    """Lower Cholesky factor ``L`` (``H = L L^T``) of a small SPD matrix, in Python floats."""
    n = H.shape[0]
    h = H.tolist()
    L = [[0.0] * n for _ in range(n)]
    for j in range(n):
        d = h[j][j] - sum(L[j][k] * L[j][k] for k in range(j))
        if not d > 0.0:
            raise PlanningError("IRIS: the analytic-center Hessian is not positive definite")
        L[j][j] = ljj = d**0.5
        for i in range(j + 1, n):
            L[i][j] = (h[i][j] - sum(L[i][k] * L[j][k] for k in range(j))) / ljj
    return np.array(L)


def _chol_solve(L: FloatArray, g: FloatArray) -> FloatArray:
    """Solve ``L L^T x = g`` by forward and back substitution (small ``n``)."""
    n = L.shape[0]
    lv = L.tolist()
    z = g.tolist()
    for i in range(n):
        z[i] = (z[i] - sum(lv[i][k] * z[k] for k in range(i))) / lv[i][i]
    for i in range(n - 1, -1, -1):
        z[i] = (z[i] - sum(lv[k][i] * z[k] for k in range(i + 1, n))) / lv[i][i]
    return np.array(z)


def _tri_inv_upper(R: FloatArray) -> FloatArray:
    """Inverse of an upper-triangular ``R`` (small ``n``, back substitution per column)."""
    n = R.shape[0]
    r = R.tolist()
    X = [[0.0] * n for _ in range(n)]
    for c in range(n):
        for i in range(n - 1, -1, -1):
            rhs = (1.0 if i == c else 0.0) - sum(r[i][k] * X[k][c] for k in range(i + 1, n))
            X[i][c] = rhs / r[i][i]
    return np.array(X)


def _closest_to_origin(E0: FloatArray, E1: FloatArray, A: FloatArray, b: FloatArray
                       ) -> tuple[FloatArray, FloatArray]:
    """Distance and closest point of each polytope ``j`` to the origin (outside all of them).

    The closest point lies on an edge (2-D: always) or is the projection onto a facet whose
    foot lies in the polytope (3-D); edges ``(m, ke, n)``, unit facets ``A (m, kf, n)``, ``b``.
    """
    D = E1 - E0
    dd = np.einsum("mkn,mkn->mk", D, D)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.clip(np.where(dd > 0, -np.einsum("mkn,mkn->mk", E0, D) / dd, 0.0), 0.0, 1.0)
    P = E0 + t[..., None] * D
    d2 = np.einsum("mkn,mkn->mk", P, P)
    if A.shape[2] >= 3:
        F = b[..., None] * A  # feet of the origin on the facet planes (m, kf, n)
        tol = 1e-9 * max(1.0, float(np.abs(b).max()))
        inside = np.all(np.einsum("mfn,mgn->mfg", F, A) <= b[:, None, :] + tol, axis=2)
        P = np.concatenate([P, F], axis=1)
        d2 = np.concatenate([d2, np.where(inside & (b < 0), b * b, np.inf)], axis=1)
    i = np.argmin(d2, axis=1)
    rows = np.arange(P.shape[0])
    q = P[rows, i]
    return np.sqrt(d2[rows, i]), q


class IrisBuilder:
    """IRIS-style convex regions keeping ``d_min`` from every obstacle.

    Parameters
    ----------
    geom : SceneGeometry
        The scene's arrays.
    iterations : int
        Most hyperplane/ellipsoid alternations per region.
    tol : float
        Stop when the ellipsoid's volume grows by less than this fraction.
    """

    shape = "iris"

    def __init__(self, geom: SceneGeometry, iterations: int = 3, tol: float = 0.02) -> None:
        self.geom = geom
        self.iterations = iterations
        self.tol = tol

    def prepare(self, samples: FloatArray) -> None:
        """Nothing to precompute (the builder protocol of :func:`~.factory.make_builder`)."""
        return None

    def first_inside(self, samples: FloatArray, tol: float) -> None:
        """Not available (each set is grown on demand): Algorithm 2 tests the samples."""
        return None

    def _hyperplanes(
        self, y_s: FloatArray, c: FloatArray, C: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Workspace facets plus one ``d_min``-shifted separating hyperplane per needed obstacle.

        The obstacles are visited nearest first in the metric of the ellipsoid ``{c + C u}``;
        an obstacle already ``d_min`` behind an earlier plane needs none.
        """
        g = self.geom
        ob = g.obs
        d = g.d_safe
        A_rows = [g.ws.A]
        b_rows = [g.ws.b]
        if ob.m == 0:
            return g.ws.A, g.ws.b
        Ci = _tri_inv_upper(C)  # C is upper triangular (see _ellipsoid)
        # obstacles in ellipsoid coordinates u = C^{-1}(x - c)
        E0 = np.einsum("ij,mvj->mvi", Ci, ob.E0 - c)
        E1 = np.einsum("ij,mvj->mvi", Ci, ob.E1 - c)
        A = np.einsum("mfj,ji->mfi", ob.A, C)
        nrm = np.linalg.norm(A, axis=2, keepdims=True)
        bb = (ob.b - np.einsum("mfj,j->mf", ob.A, c)) / nrm[..., 0]
        n = g.dim
        dist, qt = _closest_to_origin(E0, E1, A / nrm, bb)
        order = np.argsort(dist)
        planes_a: list[FloatArray] = []
        planes_b: list[float] = []
        for j in order:
            Vj = ob.V[j]
            if any(np.min(Vj @ a) - bv >= d for a, bv in zip(planes_a, planes_b, strict=True)):
                continue
            a = Ci.T @ qt[j]
            a /= np.linalg.norm(a)
            bv = float(np.min(Vj @ a)) - d  # supporting hyperplane of O_j, shifted by d
            gap = 1e-9 * max(1.0, g.extent)
            if not (a @ y_s < bv - gap and a @ c < bv - gap):
                # Euclidean fallback through the closest point of the obstacle to y_s
                Oj = ob.take(slice(j, j + 1))
                zz = y_s[None, None, :]
                _, _, qe = poly_dist(zz, zz, zz, np.zeros((1, 0, n)), np.zeros((1, 0)), Oj)
                a = qe[0] - y_s
                a /= np.linalg.norm(a)
                bv = float(np.min(Vj @ a)) - d
                if not a @ y_s < bv - gap:
                    raise PlanningError(
                        f"IRIS: seed {y_s.tolist()} is not separated from obstacle {j} by d_min"
                    )
            planes_a.append(a)
            planes_b.append(bv)
        A_rows.append(np.array(planes_a))
        b_rows.append(np.array(planes_b))
        return np.vstack(A_rows), np.concatenate(b_rows)

    @staticmethod
    def _ellipsoid(A: FloatArray, b: FloatArray, x0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Analytic center (damped Newton from ``x0``) and its Dikin ellipsoid scaled to touch.

        The ``n x n`` Newton systems (2-D/3-D) are solved through an explicit Cholesky factor
        (:func:`_chol_small`): numpy's batched LAPACK wrappers cost more than the arithmetic here.
        """
        x = x0.copy()
        if (b - A @ x <= 0).any():
            raise PlanningError(f"IRIS: the seed {x0.tolist()} is not strictly inside its region")
        AT = A.T
        for _ in range(30):
            s = b - A @ x
            si = 1.0 / s
            gvec = AT @ si
            H = (AT * (si * si)) @ A
            dx = -_chol_solve(_chol_small(H), gvec)
            lam2 = float(-gvec @ dx)
            # damped Newton step (1 / (1 + lambda) keeps the iterate interior), capped at 0.99 of
            # the distance to the boundary along dx
            Ad = A @ dx
            pos = Ad > 0
            t_max = float((s[pos] / Ad[pos]).min()) if pos.any() else np.inf
            t = min(1.0 / (1.0 + np.sqrt(max(lam2, 0.0))) if lam2 > 0.25 else 1.0, 0.99 * t_max)
            x = x + t * dx
            if lam2 < 1e-6:
                break
        s = b - A @ x
        si = 1.0 / s
        H = (AT * (si * si)) @ A
        # Dikin ellipsoid {x + L u : |u| <= 1} with L L^T = H^{-1}: L = R^{-1}, H = R^T R
        L = _tri_inv_upper(_chol_small(H).T)
        r = float((s / np.sqrt(((A @ L) ** 2).sum(axis=1))).min())
        return x, r * L

    def __call__(self, y_s: FloatArray, checked: bool = False) -> tuple[HSet, float]:
        """The region grown from the seed ``y_s`` and ``alpha = NaN`` (not a homothety).

        ``checked`` (the builder protocol) changes nothing: the growth needs the clearance.
        """
        g = self.geom
        n = g.dim
        c = y_s.copy()
        r0 = 0.25 * min(float(g.clearance(y_s)[0]) - g.d_safe, 0.01 * g.extent)
        C = max(r0, 1e-9) * np.eye(n)
        vol = 0.0
        A = b = None
        for _ in range(self.iterations):
            A, b = self._hyperplanes(y_s, c, C)
            x0 = c if np.all(A @ c < b) else y_s  # warm start at the last center
            c_new, C_new = self._ellipsoid(A, b, x0)
            v = abs(float(np.linalg.det(C_new)))
            c, C = c_new, C_new
            if vol > 0 and v < vol * (1 + self.tol):
                break
            vol = v
        if A is None or b is None:
            raise PlanningError(f"IrisBuilder needs iterations >= 1, got {self.iterations}")
        # independent safety check on the obstacle vertices (all rows, before pruning)
        nrm = np.linalg.norm(A, axis=1)
        An, bn = A / nrm[:, None], b / nrm
        ob = g.obs
        if ob.m:
            sep = np.min(ob.V @ An.T, axis=1) - bn  # (m, rows): min over each obstacle
            bad = np.flatnonzero(~(np.max(sep, axis=1) >= g.d_safe - 1e-12))
            if bad.size:
                raise PlanningError(
                    f"IRIS region at {y_s.tolist()} is not separated from obstacle {int(bad[0])}"
                )
        if not np.all(An @ y_s <= bn):
            raise PlanningError(f"IRIS region lost its seed {y_s.tolist()}")
        return HSet(An, bn, error=PlanningError), float("nan")
