"""Benchmark the offline phase and print JSON.

For the named scenes and 20 seeded random scenes (2-D/3-D, axis-aligned/rotated) it reports the
median end-to-end time and its split, the set counts before/after Algorithm 3, the minimum
clearance and the ``verify()`` result; side by side, Algorithm 1 on the same centers solved by a
parametrised cvxpy model of the Lemma 4.1 SOCP (Clarabel), the ratio of time per safe set and the
largest alpha difference. With ``--shapes`` it also compares the set shapes on set count and
covered area/volume.

Usage::

    python scripts/bench_planning.py [--repeats 5] [--cvxpy-centers 30] [--shapes] [--quick]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from safe_deepc_gym.planning import (  # noqa: E402
    PlanningError,
    SceneGeometry,
    alpha_bisection,
    alpha_exact_batch,
    plan_safe_sets,
)
from safe_deepc_gym.scenes import SCENE_NAMES, Scene, get_scene, random_scene  # noqa: E402


class CvxpyBisection:
    """Algorithm 1 with a parametrised cvxpy model of (7): ``h`` is a ``cp.Parameter``.

    ``Pi(alpha)`` is tested in phase-1 form (always feasible, bounded): maximise
    ``sum_i t_i`` with ``t_i <= -o_i^T mu_i - h^T lambda_i`` and ``t_i <= d_min`` over the other
    constraints of (7); ``Pi(alpha)`` is non-empty iff every ``t_i`` reaches ``d_min``.
    """

    def __init__(self, scene: Scene, solver: str = "CLARABEL") -> None:
        import cvxpy as cp

        F = scene.workspace.A
        self.F, self.f = F, scene.workspace.b
        self.h = cp.Parameter(F.shape[0])
        cons = []
        m = len(scene.obstacles)
        self.t = cp.Variable(m)
        self.d_min = scene.d_min
        for i, o in enumerate(scene.obstacles):
            lam = cp.Variable(F.shape[0], nonneg=True)
            mu = cp.Variable(o.n_constraints, nonneg=True)
            z = cp.Variable(scene.dim)
            cons += [
                self.t[i] <= -o.b @ mu - self.h @ lam,
                self.t[i] <= scene.d_min,
                o.A.T @ mu - z == 0,
                F.T @ lam + z == 0,
                cp.norm(z, 2) <= 1,
            ]
        self.prob = cp.Problem(cp.Maximize(cp.sum(self.t)), cons)
        self.solver = solver
        self.cp = cp

    def nonempty(self, y_s: np.ndarray, alpha: float) -> bool:
        self.h.value = alpha * self.f + (1 - alpha) * (self.F @ y_s)
        try:
            self.prob.solve(solver=self.solver)
        except self.cp.error.SolverError:
            self.prob.solve(solver="SCS", eps=1e-9)
        return bool(np.all(self.t.value >= self.d_min - 1e-7))

    def alpha(self, y_s: np.ndarray, eps: float = 1e-3) -> float:
        lo, hi, mid = 0.0, 1.0, 0.5
        while hi - lo > eps:
            if self.nonempty(y_s, mid):
                lo = mid
            else:
                hi = mid
            mid = 0.5 * (lo + hi)
        return lo


def coverage(plan, n: int = 20000, seed: int = 0) -> float:
    """Monte-Carlo area/volume of the union of the plan's sets (m^2 or m^3)."""
    sc = plan.scene
    lo, hi = sc.workspace.bounds
    rng = np.random.default_rng(seed)
    P = lo + rng.random((n, sc.dim)) * (hi - lo)
    cov = np.zeros(n, dtype=bool)
    for S in plan.sets:
        cov |= S.contains(P)
    return float(cov.mean() * np.prod(hi - lo))


def bench_scene(scene: Scene, repeats: int, n_cvx: int) -> dict:
    plan_safe_sets(scene)  # warm-up
    runs = [plan_safe_sets(scene) for _ in range(repeats)]
    plan = runs[-1]
    med = {k: statistics.median(r.timings[k] for r in runs) for k in plan.timings}
    rep = plan.verify()
    n_before = plan.n_sets_before_simplification
    centers = np.asarray(plan.info["centers_before"])
    out = {
        "scene": scene.name,
        "dim": scene.dim,
        "n_obstacles": len(scene.obstacles),
        "rotated": not all(o.is_box for o in scene.obstacles),
        "time_total_s": med["total"],
        "time_path_s": med["path"],
        "time_sets_s": med["sets"],
        "time_simplification_s": med["simplification"],
        "resolution": plan.info["resolution"],
        "n_samples": plan.info["n_samples"],
        "n_interpolated": plan.info["n_interpolated"],
        "sets_before": n_before,
        "sets_after": plan.n_sets,
        "min_clearance": rep.min_clearance,
        "d_min": scene.d_min,
        "clearance_ok": bool(rep.min_clearance >= scene.d_min),
        "verify_ok": rep.ok,
        "failures": rep.failures,
    }
    # Algorithm 1 per safe set: ours (exact, batch and single; bisection) vs cvxpy
    geom = SceneGeometry(scene)
    sel = centers[np.linspace(0, len(centers) - 1, min(n_cvx, len(centers))).astype(int)]
    t = time.perf_counter()
    for _ in range(repeats):
        a_ex, _ = alpha_exact_batch(geom, centers)
    t_batch = (time.perf_counter() - t) / repeats / len(centers)
    t = time.perf_counter()
    a_sel = np.array([alpha_exact_batch(geom, y[None])[0][0] for y in sel])
    t_single = (time.perf_counter() - t) / len(sel)
    t = time.perf_counter()
    a_bis = np.array([alpha_bisection(geom, y) for y in sel])
    t_bis = (time.perf_counter() - t) / len(sel)
    out["per_set_plan_s"] = med["sets"] / max(1, n_before - 1)
    out["per_set_exact_batch_s"] = t_batch
    out["per_set_exact_single_s"] = t_single
    out["per_set_bisection_ours_s"] = t_bis
    try:
        cvx = CvxpyBisection(scene)
        cvx.alpha(sel[0])  # compile
        t = time.perf_counter()
        a_cvx = np.array([cvx.alpha(y) for y in sel])
        t_cvx = (time.perf_counter() - t) / len(sel)
        out["per_set_cvxpy_bisection_s"] = t_cvx
        out["ratio_cvxpy_vs_plan_per_set"] = t_cvx / out["per_set_plan_s"]
        out["ratio_cvxpy_vs_exact_single"] = t_cvx / t_single
        out["max_alpha_diff_exact_vs_cvxpy"] = float(np.max(np.abs(a_sel - a_cvx)))
        out["max_alpha_diff_ours_bisection_vs_cvxpy"] = float(np.max(np.abs(a_bis - a_cvx)))
    except ImportError:
        out["cvxpy"] = "not installed"
    out["max_alpha_diff_exact_vs_bisection"] = float(np.max(np.abs(a_sel - a_bis)))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cvxpy-centers", type=int, default=30)
    ap.add_argument("--shapes", action="store_true", help="compare homothety / box / iris sets")
    ap.add_argument("--quick", action="store_true", help="4 random scenes instead of 20")
    args = ap.parse_args()
    scenes = [get_scene(n) for n in SCENE_NAMES]
    specs = [(s, 2, False) for s in range(5)] + [(s, 2, True) for s in range(5, 10)]
    specs += [(s, 3, False) for s in range(10, 15)] + [(s, 3, True) for s in range(15, 20)]
    if args.quick:
        specs = specs[::5]
    scenes += [random_scene(s, dim=d, rotated=r) for s, d, r in specs]
    results = []
    for sc in scenes:
        try:
            results.append(bench_scene(sc, args.repeats, args.cvxpy_centers))
        except PlanningError as e:
            results.append({"scene": sc.name, "error": str(e), "verify_ok": False})
        print(f"# {sc.name} done", file=sys.stderr)
    ok = [r for r in results if "error" not in r]
    named = [r for r in ok if r["scene"] in SCENE_NAMES]
    ratios = [r["ratio_cvxpy_vs_plan_per_set"] for r in ok if "ratio_cvxpy_vs_plan_per_set" in r]
    summary = {
        "n_scenes": len(results),
        "verify_pass_rate": sum(r.get("verify_ok", False) for r in results) / len(results),
        "all_clearances_ge_dmin": all(r["clearance_ok"] for r in ok),
        "named_total_s": {r["scene"]: round(r["time_total_s"], 4) for r in named},
        "named_sets_before_after": {r["scene"]: [r["sets_before"], r["sets_after"]] for r in named},
        "median_ratio_cvxpy_vs_plan_per_set": statistics.median(ratios) if ratios else None,
        "min_ratio_cvxpy_vs_plan_per_set": min(ratios) if ratios else None,
        "max_alpha_diff_exact_vs_cvxpy": max(
            (r.get("max_alpha_diff_exact_vs_cvxpy", 0.0) for r in ok), default=None
        ),
    }
    report: dict = {"summary": summary, "scenes": results}
    if args.shapes:
        comp = []
        for name in SCENE_NAMES:
            row = {"scene": name}
            for shape in ("homothety", "box", "iris"):
                p = plan_safe_sets(name, set_shape=shape)
                row[shape] = {
                    "sets_before": p.n_sets_before_simplification,
                    "sets_after": p.n_sets,
                    "covered": round(coverage(p), 4),
                    "time_total_s": round(p.timings["total"], 4),
                    "verify_ok": p.verify().ok,
                }
            comp.append(row)
        report["shapes"] = comp
    print(json.dumps(report, indent=1, default=float))


if __name__ == "__main__":
    main()
