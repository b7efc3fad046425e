"""Benchmark the offline phase and print JSON (also written to docs/results/bench_planning.json).

One row per named scene and per 20 seeded random scenes (5 each of 2-D/3-D x axis-aligned/rotated
boxes). Every timed plan runs on a freshly made scene object (nothing derived from the scene by
an earlier plan is reused: a user's first plan). Per scene and set shape (homothety, box, iris):
the median over ``--repeats`` plans of the
end-to-end wall time and its split (path / sets / simplification), the CPU time of this process
(stable on a loaded machine), the time per set of Algorithm 2, the set counts before/after
Algorithm 3, ``verify()`` and the minimum clearance. For the homothety, Algorithm 1 on the same
centers solved by a parametrised cvxpy model of the Lemma 4.1 SOCP (Clarabel) side by side (per
set) and the largest alpha difference.

The *yardstick* is that cvxpy Algorithm-1 time per set on six_obstacles (about 13 ms on a quiet
machine), measured before and after the scenes and sampled once per repeat while each scene's
plans run (the machine's speed drifts within minutes): the named scenes' ``scaled`` totals are
times x 13 ms / the yardstick sampled during that scene, the run's figure is the median before
and after. ``--baseline PATH`` times the same plans with another source tree's library
(e.g. main) in a child process, alternating plan by plan with this tree's, and gives the ratios.

Usage::

    python scripts/bench_planning.py [--repeats 5] [--cvxpy-centers 30] [--quick]
        [--baseline /path/to/other/tree] [--out docs/results/bench_planning.json]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

if TYPE_CHECKING:  # (a --baseline child may load an older library, without the name)
    from safe_deepc_gym.planning import SafeSetPlan, SetShape

ROOT = Path(__file__).resolve().parents[1]
if os.environ.get("BENCH_PLANNING_TREE"):  # --baseline child: the other tree's library
    sys.path.insert(0, os.environ["BENCH_PLANNING_TREE"])
else:
    sys.path.insert(0, str(ROOT))

from safe_deepc_gym.planning import (  # noqa: E402
    PlanningError,
    SceneGeometry,
    alpha_bisection,
    alpha_exact_batch,
    plan_safe_sets,
)
from safe_deepc_gym.scenes import SCENE_NAMES, Scene, get_scene, random_scene  # noqa: E402

from benchlib.yardstick import (  # noqa: E402
    YARDSTICK_QUIET_S,
    CvxpyBisection,
    Yardstick,
    yardstick,
    yardstick_sampler,
)


def coverage(plan: SafeSetPlan, n: int = 20000, seed: int = 0) -> float:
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


SHAPES: tuple[SetShape, ...] = ("homothety", "box", "iris")


def scene_specs(quick: bool) -> list[tuple[int, int, bool]]:
    """``(seed, dim, rotated)`` of the random scenes: 5 per 2-D/3-D x boxes/rotated."""
    specs = [(s, 2, False) for s in range(5)] + [(s, 2, True) for s in range(5, 10)]
    specs += [(s, 3, False) for s in range(10, 15)] + [(s, 3, True) for s in range(15, 20)]
    return specs[::5] if quick else specs


def make_scene(name: str) -> Scene:
    """A named scene or ``random_<seed>`` of :func:`scene_specs`."""
    if name in SCENE_NAMES:
        return get_scene(name)
    seed = int(name.split("_")[1])
    spec = {s: (d, r) for s, d, r in scene_specs(False)}[seed]
    return random_scene(seed, dim=spec[0], rotated=spec[1])


def _plan_row(runs: list[dict]) -> dict:
    """Medians of timed plans (``{"cpu", "timings", "sets_before", "sets_after"}`` each)."""
    med = {k: statistics.median(r["timings"][k] for r in runs) for k in runs[0]["timings"]}
    nb = runs[-1]["sets_before"]
    return {
        "time_total_s": med["total"], "time_path_s": med["path"], "time_sets_s": med["sets"],
        "time_simplification_s": med["simplification"],
        "cpu_total_s": statistics.median(r["cpu"] for r in runs),
        "per_set_s": med["sets"] / max(1, nb - 1),
        "sets_before": nb, "sets_after": runs[-1]["sets_after"],
    }


def timed_plan(name: str, shape: SetShape) -> dict:
    """One ``plan_safe_sets`` of a freshly made scene ``name`` with its CPU time.

    A new scene object per plan, made before the clocks start: nothing an earlier plan derived
    from the scene (its obstacle arrays, the planner's geometry, the A* grid) is reused, so the
    time is that of a user's first plan of the scene. ``{"error": ...}`` when it raises.
    """
    scene = make_scene(name)
    c0 = time.process_time()
    try:
        p = plan_safe_sets(scene, set_shape=shape)
    except (PlanningError, ValueError) as e:
        return {"error": str(e)}
    return {"cpu": time.process_time() - c0, "timings": dict(p.timings),
            "sets_before": p.n_sets_before_simplification, "sets_after": p.n_sets}


class Baseline:
    """A child process planning with the library of another tree, one plan per request."""

    def __init__(self, tree: str) -> None:
        env = dict(os.environ, BENCH_PLANNING_TREE=tree, PYTHONPATH=tree)
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--serve"],
                                     env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True)

    def plan(self, name: str, shape: str) -> dict:
        """:func:`timed_plan` of scene ``name`` in the child."""
        pin, pout = self.proc.stdin, self.proc.stdout
        line = ""
        if pin is not None and pout is not None and self.proc.poll() is None:
            pin.write(f"{name} {shape}\n")
            pin.flush()
            line = pout.readline()
        return json.loads(line) if line else {"error": "the baseline process ended"}


def serve() -> None:
    """``--serve``: answer ``"<scene> <shape>"`` lines with :func:`timed_plan` as JSON."""
    for line in sys.stdin:
        name, shape = line.split()
        print(json.dumps(timed_plan(name, cast("SetShape", shape)), default=float), flush=True)


def time_shapes(name: str, repeats: int, base: Baseline | None = None,
                ys: Yardstick | None = None) -> tuple[dict, dict]:
    """Median wall/CPU times of ``plan_safe_sets`` of scene ``name`` per shape.

    Each plan on a freshly made scene (:func:`timed_plan`), one warm-up plan per shape. With
    ``base`` (the scene in the other tree) the plans alternate between the two trees
    (ours first on even repeats, the baseline's first on odd ones), so that both see the same
    load; returns ``(ours, baseline)``. With ``ys``, one yardstick sample after each repeat
    (outside the timed plans).
    """
    out, bout = {}, {}
    for shape in SHAPES:
        w = timed_plan(name, shape)  # warm-up
        bw = base.plan(name, shape) if base is not None else {"error": "no baseline"}
        if "error" in w:
            out[shape] = {"error": w["error"]}
        if base is not None and "error" in bw:
            bout[shape] = {"error": bw["error"]}
        runs: list[dict] = []
        bruns: list[dict] = []
        for r in range(repeats):
            for ours in ((True, False) if r % 2 == 0 else (False, True)):
                if ours and "error" not in w:
                    runs.append(timed_plan(name, shape))
                elif not ours and base is not None and "error" not in bw:
                    bruns.append(base.plan(name, shape))
            if ys is not None:
                ys.sample()
        if runs:
            out[shape] = _plan_row(runs)
        if bruns:
            bout[shape] = _plan_row(bruns)
    return out, bout


def check_shapes(scene: Scene, timed: dict) -> None:
    """Add ``verify()``, the clearance margin and the covered area/volume of each shape's plan."""
    for shape, row in timed.items():
        if "error" in row:
            continue
        plan = plan_safe_sets(scene, set_shape=shape)
        rep = plan.verify()
        row["verify_ok"] = rep.ok
        row["covered"] = coverage(plan)
        row["min_clearance_minus_dmin"] = rep.min_clearance - scene.d_min


def combine_yardsticks(first: dict, last: dict) -> dict:
    """The yardstick measured before and after the scenes: the median of both samples."""
    if "samples_s" not in first or "samples_s" not in last:
        return first
    ts = first["samples_s"] + last["samples_s"]
    return {"median_s": statistics.median(ts), "count": len(ts),
            "median_start_s": first["median_s"], "median_end_s": last["median_s"],
            "what": first["what"] + " (measured before and after the scenes)"}


def _median(v: list[float]) -> float | None:
    return statistics.median(v) if v else None


def _scaled(t: float | None, row: dict, scale: float) -> float | None:
    """``t`` scaled by the yardstick sampled while the scene ran (else by the run's ``scale``)."""
    if t is None:
        return None
    return t * (YARDSTICK_QUIET_S / row["yardstick_s"] if "yardstick_s" in row else scale)


def summarise(rows: list[dict], ys: dict) -> dict:
    """Bar figures: named totals per shape, IRIS / box per set, ratios to the baseline."""
    scale = YARDSTICK_QUIET_S / ys["median_s"] if "median_s" in ys else None
    named = [r for r in rows if r["scene"] in SCENE_NAMES]
    out: dict = {"yardstick_s": ys.get("median_s"), "scale_to_quiet_machine": scale}
    for shape in SHAPES:
        ok = [r for r in rows if "error" not in r["shapes"][shape]]
        out[f"{shape}_named_total_s"] = {
            r["scene"]: r["shapes"][shape].get("time_total_s") for r in named}
        if scale:
            out[f"{shape}_named_total_scaled_s"] = {
                r["scene"]: _scaled(r["shapes"][shape].get("time_total_s"), r, scale)
                for r in named}
        per2 = [r["shapes"][shape]["per_set_s"] for r in ok if r["dim"] == 2]
        out[f"{shape}_per_set_median_2d_s"] = _median(per2)
        out[f"{shape}_per_set_median_all_s"] = _median([r["shapes"][shape]["per_set_s"]
                                                         for r in ok])
        n_ok = sum(r["shapes"][shape].get("verify_ok", False) for r in ok)
        out[f"{shape}_verify_pass"] = f"{n_ok}/{len(rows)}"
        rot = [r["shapes"][shape]["per_set_s"] for r in ok if r["rotated"]]
        out[f"{shape}_per_set_median_rotated_s"] = _median(rot)
        if scale:  # per set, each scene scaled by its own yardstick, by dimension and obstacles
            out[f"{shape}_per_set_scaled_median_s"] = {
                f"{d}d_{'rotated' if rotated else 'boxes'}": _median([
                    t for r in ok if r["dim"] == d and r["rotated"] == rotated
                    and (t := _scaled(r["shapes"][shape]["per_set_s"], r, scale)) is not None])
                for d in (2, 3) for rotated in (False, True)}
        base = [(r["shapes"][shape]["cpu_total_s"], r["baseline"][shape]["cpu_total_s"])
                for r in ok if "baseline" in r and "cpu_total_s" in r["baseline"].get(shape, {})]
        if base:
            out[f"{shape}_cpu_ratio_baseline_over_ours_median"] = _median([b / a for a, b in base])
            out[f"{shape}_cpu_ratio_baseline_over_ours_min"] = min(b / a for a, b in base)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cvxpy-centers", type=int, default=30)
    ap.add_argument("--quick", action="store_true", help="4 random scenes instead of 20")
    ap.add_argument("--baseline", help="another source tree to time side by side (e.g. main)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "bench_planning.json"),
                    help="JSON output ('-' for stdout only)")
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.serve:
        serve()
        return
    names = list(SCENE_NAMES) + [f"random_{s}" for s, _, _ in scene_specs(args.quick)]
    ys0 = yardstick()
    during = yardstick_sampler()
    base = Baseline(args.baseline) if args.baseline else None
    rows = []
    for name in names:
        sc = make_scene(name)
        row: dict = {"scene": name, "dim": sc.dim, "n_obstacles": len(sc.obstacles),
                     "rotated": not all(o.is_box for o in sc.obstacles)}
        k0 = len(during.samples_s) if during is not None else 0
        row["shapes"], b_row = time_shapes(name, args.repeats, base, during)
        if during is not None:  # the yardstick while this scene's plans ran
            row["yardstick_s"] = statistics.median(during.samples_s[k0:])
        if base is not None:
            row["baseline"] = b_row
        check_shapes(sc, row["shapes"])
        try:
            row["homothety_vs_cvxpy"] = bench_scene(sc, args.repeats, args.cvxpy_centers)
        except PlanningError as e:
            row["homothety_vs_cvxpy"] = {"error": str(e)}
        rows.append(row)
        print(f"# {name} done", file=sys.stderr)
    if base is not None and base.proc.stdin is not None:
        base.proc.stdin.close()  # the child ends
    ys = combine_yardsticks(ys0, yardstick())
    if during is not None:
        ys["during"] = during.result("sampled during the scenes, one sample per repeat")
    report = {"command": "python scripts/bench_planning.py " + " ".join(sys.argv[1:]),
              "yardstick": ys, "summary": summarise(rows, ys), "scenes": rows}
    text = json.dumps(report, indent=1, default=float)
    if args.out != "-":
        Path(args.out).write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
