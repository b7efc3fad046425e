"""Record the library's closed-loop behaviour, or compare it with an earlier record.

Refactoring is judged by this script: the demo on all three envs (seeds 0-9), the paper's
Table 1, the PPO comparison's arm 4 (the demo tracker) and the safety filter's stress agents
are run, and every trajectory is stored (npz) with a JSON summary of checksums, steps and
clearances.

    python scripts/record_behaviour.py --out behaviour_before.npz
    python scripts/record_behaviour.py --out behaviour_after.npz --compare behaviour_before.npz

``--compare`` prints, per case, whether the arrays are bitwise identical and otherwise the
largest absolute difference (the bar: 1e-9), and exits non-zero when a case differs by more.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from collections.abc import Callable
from typing import Any, cast

import numpy as np

ENV_IDS = ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0", "SafeDeePC-Quadcopter-v0")


def _sha(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a, dtype=np.float64).tobytes()).hexdigest()[:16]


def record_demo(arrays: dict[str, np.ndarray], summary: dict[str, Any], seeds: range) -> None:
    from safe_deepc_gym.experiments.demo import run_demo

    for env_id in ENV_IDS:
        for seed in seeds:
            # the quadcopter in the record's units: the rotor thrusts in N (the paper's)
            kw = {"normalize_actions": False} if "Quadcopter" in env_id else None
            r = run_demo(env_id, seed=seed, out_dir=None, env_kwargs=kw)
            key = f"demo/{env_id}/{seed}"
            arrays[key + "/outputs"] = r.outputs
            arrays[key + "/inputs"] = r.inputs
            summary[key] = {"steps": r.steps, "reached": r.reached,
                            "min_clearance": r.min_clearance, "fallbacks": r.fallbacks,
                            "sha_outputs": _sha(r.outputs), "sha_inputs": _sha(r.inputs)}
            print(key, summary[key], flush=True)


def record_table1(arrays: dict[str, np.ndarray], summary: dict[str, Any]) -> None:
    from safe_deepc_gym.experiments.reproduction import run_table1

    res = run_table1(seed=0)
    for name, run in res.runs.items():
        key = f"table1/{name}"
        arrays[key + "/outputs"] = run.outputs
        arrays[key + "/inputs"] = run.inputs
        summary[key] = {"steps": run.steps, "reached": run.reached, "J_p": run.cost,
                        "min_clearance": run.min_clearance, "fallbacks": run.fallbacks,
                        "sha_outputs": _sha(run.outputs), "sha_inputs": _sha(run.inputs)}
        print(key, summary[key], flush=True)


def _rollout(env: Any, act: Any, n: int, seed: int, options: Any = None) -> dict[str, Any]:
    ys, us, cl = [], [], []
    for ep in range(n):
        obs, info = env.reset(seed=seed * 1000 + ep, options=options)
        ys.append(np.asarray(info["output"], dtype=np.float64))
        cl.append(float(info["clearance"]))
        done = False
        while not done:
            obs, _, term, trunc, info = env.step(act(obs, info))
            ys.append(np.asarray(info["output"], dtype=np.float64))
            us.append(np.asarray(info["applied_action"], dtype=np.float64))
            cl.append(float(info["clearance"]))
            done = term or trunc
    return {"outputs": np.array(ys), "inputs": np.array(us), "clearance": np.array(cl)}


def record_ppo_arm4_and_filter(arrays: dict[str, np.ndarray], summary: dict[str, Any]) -> None:
    import gymnasium as gym

    from safe_deepc_gym.experiments.ppo import adversarial_action, build_demo_tracker
    from safe_deepc_gym.experiments.ppo_arms import make_study_env

    def make_env(env_id: str, *, filtered: bool, seed: int, noisy: bool) -> Any:
        # the settings of the record: 60-step episodes, SafetyFilter(T_ini=20, N=10)
        return make_study_env(env_id, noisy=noisy, shield=filtered, seed=seed,
                              max_episode_steps=60, filter_kwargs={"T_ini": 20, "N": 10})

    eval_episodes = 2
    for env_id in ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0"):
        for noisy in (False, True):
            env = make_env(env_id, filtered=False, seed=0, noisy=noisy)
            tracker = build_demo_tracker(env, env_id, 0)

            def act(obs: Any, info: Any, tracker: Any = tracker) -> Any:
                if "applied_action" in info:
                    tracker.observe(info["applied_action"], info["output"])
                else:
                    tracker.reset()
                return tracker.predict(obs, output=info["output"])[0]

            out = _rollout(env, act, eval_episodes, 0)
            _store(arrays, summary, f"arm4/{env_id}/noisy={noisy}", out)
            fenv = make_env(env_id, filtered=True, seed=0, noisy=noisy)
            rng = np.random.default_rng(0)
            box = fenv.action_space
            if not isinstance(box, gym.spaces.Box):
                raise TypeError(f"{env_id}: expected a Box action space, got {box}")
            def random_agent(obs: Any, info: dict[str, Any], rng: np.random.Generator = rng,
                             box: gym.spaces.Box = box) -> np.ndarray:
                return rng.uniform(box.low, box.high).astype(np.float32)

            def adversarial_agent(obs: Any, info: dict[str, Any], fenv: Any = fenv
                                  ) -> np.ndarray:
                return adversarial_action(fenv, info["output"])

            agents: dict[str, Callable[[Any, dict[str, Any]], np.ndarray]] = {
                "random": random_agent, "adversarial": adversarial_agent}
            for name, a in agents.items():
                out = _rollout(fenv, a, 3, 0, options={"random_start": True})
                _store(arrays, summary, f"filter/{env_id}/noisy={noisy}/{name}", out)


def _store(arrays: dict[str, np.ndarray], summary: dict[str, Any], key: str,
           out: dict[str, np.ndarray]) -> None:
    for k, v in out.items():
        arrays[f"{key}/{k}"] = v
    summary[key] = {"steps": len(out["inputs"]), "min_clearance": float(out["clearance"].min()),
                    "sha_outputs": _sha(out["outputs"]), "sha_inputs": _sha(out["inputs"])}
    print(key, summary[key], flush=True)


def compare(new: dict[str, np.ndarray], old_path: str, tol: float) -> int:
    old = dict(np.load(old_path))
    bad = 0
    for key in sorted(set(old) | set(new)):
        if key not in old or key not in new:
            print(f"MISSING {key}")
            bad += 1
            continue
        a, b = old[key], new[key]
        if a.shape != b.shape:
            print(f"SHAPE  {key}: {a.shape} -> {b.shape}")
            bad += 1
        elif np.array_equal(a, b):
            continue
        else:
            d = float(np.max(np.abs(a - b)))
            flag = "OK" if d <= tol else "DIFF"
            bad += d > tol
            print(f"{flag:6s} {key}: max |diff| {d:.3e}")
    print(json.dumps({"cases": len(old), "failing": bad, "tol": tol}))
    return 1 if bad else 0


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", required=True, help="npz file for the trajectories (+ .json summary)")
    p.add_argument("--compare", help="an earlier npz record to compare against")
    p.add_argument("--tol", type=float, default=1e-9)
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--only", choices=("demo", "table1", "ppo"), action="append")
    args = p.parse_args()
    from safe_deepc_gym.experiments.demo import limit_blas_threads

    limit_blas_threads(1)
    arrays: dict[str, np.ndarray] = {}
    summary: dict[str, Any] = {}
    t0 = time.perf_counter()
    only = set(args.only or ("demo", "table1", "ppo"))
    if "demo" in only:
        record_demo(arrays, summary, range(args.seeds))
    if "table1" in only:
        record_table1(arrays, summary)
    if "ppo" in only:
        record_ppo_arm4_and_filter(arrays, summary)
    np.savez_compressed(args.out, **cast(dict[str, Any], arrays))
    with open(args.out.removesuffix(".npz") + ".json", "w") as f:
        json.dump(summary, f, indent=1, sort_keys=True)
    print(f"recorded {len(summary)} cases in {time.perf_counter() - t0:.0f} s", flush=True)
    return compare(arrays, args.compare, args.tol) if args.compare else 0


if __name__ == "__main__":
    sys.exit(main())
