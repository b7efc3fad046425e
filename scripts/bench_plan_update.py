"""Benchmark ``SafeSetPlan.update`` (the chain repaired after one obstacle is added); prints JSON.

For every 2-D named scene and set shape, the plan is made once; a 0.1 m square obstacle is put
beside the path (``obstacle_beside_path``: ``d_min`` + 5 cm from the middle sample, so it cuts
into the sets around it) and, as a harder case, on the path (the sets there cannot be cut: a
local re-search). ``update`` runs ``--repeats`` times from the original plan; the median
milliseconds (repair and the independent verification included) and what was rebuilt are
reported, as wall time and as this process's CPU time (``median_cpu_ms``: what a loaded machine
does not inflate). The bar is a verified chain in <= 10 ms.

Usage: ``python scripts/bench_plan_update.py [--repeats 21] [--out bench_plan_update.json]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from safe_deepc_gym.planning import PlanningError, plan_safe_sets  # noqa: E402
from safe_deepc_gym.planning.repair import obstacle_beside_path, repair_plan  # noqa: E402
from safe_deepc_gym.scenes import Scene  # noqa: E402

SCENES = ("six_obstacles", "two_obstacles", "mecanum_lab")
SHAPES = ("box", "homothety")
CASES = {"beside_path": 0.05, "on_path": None}


def bench(name: str, shape: str, case: str, repeats: int) -> dict:
    plan = plan_safe_sets(name, set_shape=shape)  # type: ignore[arg-type]
    sc = plan.scene
    given = CASES[case]
    gap = given if given is not None else -0.05 - sc.d_min
    obstacle = obstacle_beside_path(plan, side=0.1, gap=gap)
    new_scene = Scene(sc.workspace, (*sc.obstacles, obstacle), sc.start, sc.target, sc.d_min,
                      sc.name)
    times, cpu, rep = [], [], None
    row = {"scene": name, "set_shape": shape, "case": case, "n_sets": plan.n_sets,
           "obstacle_bounds": [b.tolist() for b in obstacle.bounds]}
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        try:
            new, rep = repair_plan(plan, new_scene, plan_safe_sets)
        except PlanningError as e:  # the new obstacle closes the passage: no chain exists
            return {**row, "error": str(e)[:200]}
        times.append(1e3 * (time.perf_counter() - t0))
        cpu.append(1e3 * (time.process_time() - c0))
    assert rep is not None
    t0 = time.perf_counter()
    ok = new.verify().ok
    verify_ms = 1e3 * (time.perf_counter() - t0)
    return {**row, "n_sets_after": new.n_sets, **rep.summary(), "verified_again": ok,
            "median_ms": round(statistics.median(times), 3),
            "median_cpu_ms": round(statistics.median(cpu), 3),
            "max_ms": round(max(times), 3), "verify_only_ms": round(verify_ms, 3),
            "plan_from_scratch_ms": round(1e3 * plan.timings["total"], 1),
            "within_10ms": statistics.median(cpu) <= 10.0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=21)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    rows = [bench(n, s, c, args.repeats) for n in SCENES for s in SHAPES for c in CASES]
    out = {"python": platform.python_version(), "repeats": args.repeats, "results": rows}
    text = json.dumps(out, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
