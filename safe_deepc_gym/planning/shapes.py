"""Set shapes for Algorithm 2: the paper's homothety and two less conservative alternatives.

Every builder maps a center ``y_s`` (clearance ``> d_min``) to a convex polytope that contains
``y_s``, lies in the workspace and keeps ``d_min`` from every obstacle:

* :class:`HomothetyBuilder` - ``Ybar(y_s, alpha*)`` of eq. (5), ``alpha*`` exact or by bisection;
* :class:`BoxBuilder` - an axis-aligned box grown face by face until a face would come within
  ``d_min`` of an obstacle (closed form per face; box workspace and box obstacles only);
* :class:`IrisBuilder` - an IRIS-style polytope: separating hyperplanes from the obstacles (each
  shifted by ``d_min``), alternated with an inscribed ellipsoid (the Dikin ellipsoid of the
  analytic center, scaled until it touches a facet - a cheap stand-in for the maximum-volume
  inscribed ellipsoid; the ellipsoid only steers the hyperplanes, safety comes from the shifted
  hyperplanes and is re-checked on the vertices of each obstacle).
"""

from __future__ import annotations

from typing import Literal, TypeGuard, get_args

import numpy as np
from numpy.typing import NDArray

from ..geometry import Polytope
from ..geometry.distance import PolyArrays, poly_dist
from ..geometry.sets import BoxSet, HSet
from ._errors import PlanningError
from .safe_set import SceneGeometry, alpha_bisection, alpha_exact_batch

FloatArray = NDArray[np.float64]

#: The ``set_shape`` options of :func:`~safe_deepc_gym.planning.plan_safe_sets`.
SetShape = Literal["homothety", "box", "iris"]
#: The values of :data:`SetShape`, in order.
SET_SHAPES: tuple[SetShape, ...] = get_args(SetShape)


def is_set_shape(value: object) -> TypeGuard[SetShape]:
    """True if ``value`` is one of :data:`SET_SHAPES` (narrows ``str`` to :data:`SetShape`)."""
    return value in SET_SHAPES


class HomothetyBuilder:
    """The paper's sets ``Ybar(y_s, alpha)``; alphas of known samples are computed in one batch."""

    shape = "homothety"

    def __init__(
        self,
        geom: SceneGeometry,
        method: Literal["exact", "bisection"] = "exact",
        eps: float = 1e-3,
    ) -> None:
        if method not in ("exact", "bisection"):
            raise PlanningError(f"method must be 'exact' or 'bisection', got {method!r}")
        self.geom = geom
        self.method = method
        self.eps = eps
        self._cache: dict[bytes, float] = {}

    def prepare(self, samples: FloatArray) -> None:
        """Compute the alphas of all samples at once (exact method only)."""
        if self.method == "exact" and samples.shape[0]:
            a, _ = alpha_exact_batch(self.geom, samples)
            for y, ai in zip(samples, a, strict=True):
                self._cache[y.tobytes()] = float(ai)

    def alpha(self, y_s: FloatArray) -> float:
        """``alpha*`` at ``y_s`` (cached)."""
        key = y_s.tobytes()
        if key not in self._cache:
            if self.method == "exact":
                self._cache[key] = float(alpha_exact_batch(self.geom, y_s[None])[0][0])
            else:
                self._cache[key] = alpha_bisection(self.geom, y_s, self.eps)
        return self._cache[key]

    def __call__(self, y_s: FloatArray) -> tuple[Polytope | BoxSet, float]:  # noqa: D102
        a = self.alpha(y_s)
        if not a > 0:
            raise PlanningError(f"alpha = {a} at y_s = {y_s.tolist()}: the set is a point")
        g = self.geom
        if g.ws_box:
            return BoxSet(y_s + a * (g.ws_lo - y_s), y_s + a * (g.ws_hi - y_s)), a
        return g.homothety(y_s, a), a


class BoxBuilder:
    """Axis-aligned boxes inflated face by face (round robin, bounded growth per round)."""

    shape = "box"

    def __init__(self, geom: SceneGeometry, rounds: int = 12) -> None:
        if not geom.ws_box or not geom.obs_box:
            raise PlanningError(
                "set_shape='box' needs a box workspace and axis-aligned box obstacles; "
                "use set_shape='homothety' or 'iris' for rotated obstacles"
            )
        self.geom = geom
        self.rounds = rounds

    def prepare(self, samples: FloatArray) -> None:  # noqa: D102 - nothing to precompute
        return None

    def clearance(self, X: FloatArray) -> FloatArray:
        """Distance to the nearest obstacle bounding box (what this shape keeps ``d_min`` from)."""
        g = self.geom
        P = np.atleast_2d(X)
        if g.n_obs == 0:
            return np.full(P.shape[0], np.inf)
        q = P[:, None, :]
        gap = np.maximum(np.maximum(g.olo - q, q - g.ohi), 0.0)
        return np.sqrt(np.min(np.sum(gap * gap, axis=-1), axis=-1))

    def __call__(self, y_s: FloatArray) -> tuple[BoxSet, float]:  # noqa: D102
        g = self.geom
        d2 = g.d_safe**2
        olo, ohi = g.olo, g.ohi
        c_box = (
            float(np.sqrt(np.min(np.sum(np.maximum(np.maximum(olo - y_s, y_s - ohi), 0) ** 2, 1))))
            if g.n_obs
            else np.inf
        )
        if not c_box > g.d_safe:
            raise PlanningError(
                f"center {y_s.tolist()} is within d_min of an obstacle's bounding box; "
                "set_shape='box' treats general obstacles by their bounding boxes"
            )
        # start from the cube inscribed in the ball of radius clearance - d (y_s stays interior)
        h0 = min(0.999 * (c_box - g.d_safe) / np.sqrt(g.dim), 0.05 * g.extent)
        lo = np.maximum(y_s - h0, g.ws_lo)
        hi = np.minimum(y_s + h0, g.ws_hi)
        ext = g.ws_hi - g.ws_lo
        n = g.dim
        for rnd in range(self.rounds + 1):
            delta = ext / self.rounds * (rnd + 1) if rnd < self.rounds else np.full(n, np.inf)
            grew = False
            for k in range(n):
                for side in (1, -1):
                    if g.n_obs:
                        gap = np.maximum(np.maximum(olo - hi, lo - ohi), 0.0)
                        gap2 = gap * gap
                        G = gap2.sum(axis=1) - gap2[:, k]
                        need = np.sqrt(np.maximum(d2 - G, 0.0))
                        if side > 0:
                            ahead = (olo[:, k] >= hi[k]) & (G < d2)
                            lim_o = np.min(np.where(ahead, olo[:, k] - need, np.inf))
                        else:
                            ahead = (ohi[:, k] <= lo[k]) & (G < d2)
                            lim_o = np.max(np.where(ahead, ohi[:, k] + need, -np.inf))
                    else:
                        lim_o = np.inf * side
                    if side > 0:
                        new = min(g.ws_hi[k], hi[k] + delta[k], lim_o)
                        if new > hi[k] + 1e-12:
                            hi[k] = new
                            grew = True
                    else:
                        new = max(g.ws_lo[k], lo[k] - delta[k], lim_o)
                        if new < lo[k] - 1e-12:
                            lo[k] = new
                            grew = True
            if not grew and rnd >= self.rounds:
                break
        if np.any(hi - lo <= 1e-12):
            raise PlanningError(f"the box grown at {y_s.tolist()} is flat (sides {hi - lo})")
        return BoxSet(lo, hi), float("nan")


class IrisBuilder:
    """IRIS-style convex regions keeping ``d_min`` from every obstacle."""

    shape = "iris"

    def __init__(self, geom: SceneGeometry, iterations: int = 3, tol: float = 0.02) -> None:
        self.geom = geom
        self.iterations = iterations
        self.tol = tol

    def prepare(self, samples: FloatArray) -> None:  # noqa: D102
        return None

    def _hyperplanes(
        self, y_s: FloatArray, c: FloatArray, C: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        g = self.geom
        ob = g.obs
        d = g.d_safe
        A_rows = [g.ws.A]
        b_rows = [g.ws.b]
        if ob.m == 0:
            return g.ws.A, g.ws.b
        Ci = np.linalg.inv(C)
        # obstacles in ellipsoid coordinates u = C^{-1}(x - c)
        V = np.einsum("ij,mvj->mvi", Ci, ob.V - c)
        E0 = np.einsum("ij,mvj->mvi", Ci, ob.E0 - c)
        E1 = np.einsum("ij,mvj->mvi", Ci, ob.E1 - c)
        A = np.einsum("mfj,ji->mfi", ob.A, C)
        nrm = np.linalg.norm(A, axis=2, keepdims=True)
        bb = (ob.b - np.einsum("mfj,j->mf", ob.A, c)) / nrm[..., 0]
        Ot = PolyArrays(V, A / nrm, bb, E0, E1, V.min(1), V.max(1))
        n = g.dim
        z = np.zeros((ob.m, 1, n))
        dist, _, qt = poly_dist(z, z, z, np.zeros((ob.m, 0, n)), np.zeros((ob.m, 0)), Ot)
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
        """Analytic center (damped Newton from ``x0``) and its Dikin ellipsoid scaled to touch."""
        x = x0.copy()
        if np.any(b - A @ x <= 0):
            raise PlanningError(f"IRIS: the seed {x0.tolist()} is not strictly inside its region")
        for _ in range(30):
            s = b - A @ x
            gvec = A.T @ (1 / s)
            H = (A / s[:, None] ** 2).T @ A
            dx = -np.linalg.solve(H, gvec)
            lam2 = float(-gvec @ dx)
            # damped Newton step (1 / (1 + lambda) keeps the iterate interior), capped at 0.99 of
            # the distance to the boundary along dx
            Ad = A @ dx
            pos = Ad > 0
            t_max = float(np.min(s[pos] / Ad[pos])) if np.any(pos) else np.inf
            t = min(1.0 / (1.0 + np.sqrt(max(lam2, 0.0))) if lam2 > 0.25 else 1.0, 0.99 * t_max)
            x = x + t * dx
            if lam2 < 1e-6:
                break
        s = b - A @ x
        H = (A / s[:, None] ** 2).T @ A
        L = np.linalg.cholesky(np.linalg.inv(H))
        r = float(np.min(s / np.linalg.norm(A @ L, axis=1)))
        return x, r * L

    def __call__(self, y_s: FloatArray) -> tuple[HSet, float]:  # noqa: D102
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


def make_builder(
    geom: SceneGeometry,
    set_shape: str,
    method: Literal["exact", "bisection"],
    eps: float,
) -> HomothetyBuilder | BoxBuilder | IrisBuilder:
    """Factory for the ``set_shape`` option of :func:`plan_safe_sets`."""
    if set_shape == "homothety":
        return HomothetyBuilder(geom, method=method, eps=eps)
    if set_shape == "box":
        return BoxBuilder(geom)
    if set_shape == "iris":
        return IrisBuilder(geom)
    raise PlanningError(f"set_shape must be 'homothety', 'box' or 'iris', got {set_shape!r}")
