"""Another source tree's tracker beside this one's, in lockstep in one process.

:func:`baseline_policies` imports the other tree's library beside this one (its modules kept
apart); :func:`predict_lockstep` times both trackers' ``predict`` calls step by step in
alternating order, so that both see the same load.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from safe_deepc_gym.control import DeePCTracker

from .report import tail_stats_ms


def baseline_policies(tree: str, env_ids: Sequence[str]) -> list[tuple[Any, Any]]:
    """``(env, DeePCTracker.from_env(env, seed=0))`` per env id with another tree's library.

    The library's modules are set aside, the other source tree's (e.g. the main branch) are
    imported from ``tree``, the envs made and the trackers built with them (``from_env``
    imports lazily), then the library's modules are put back: the baseline trackers keep their
    own modules (through their functions' globals) while everything else in this process uses
    the library as before.
    """
    import sys

    import gymnasium as gym

    def ours() -> list[str]:
        return [k for k in sys.modules if k == "safe_deepc_gym" or k.startswith("safe_deepc_gym.")]

    saved = {k: sys.modules.pop(k) for k in ours()}
    root = str(Path(tree).resolve())
    sys.path.insert(0, root)
    try:
        import safe_deepc_gym.control as other
        import safe_deepc_gym.envs  # noqa: F401 - the env ids (their envs: the other tree's)

        if not str(Path(other.__file__).resolve()).startswith(root):
            raise RuntimeError(f"the baseline library did not load from {root}: {other.__file__}")
        out = []
        for env_id in env_ids:
            env = gym.make(env_id)
            out.append((env, other.DeePCTracker.from_env(env, seed=0)))
    finally:
        sys.path.remove(root)
        for k in ours():
            del sys.modules[k]
        sys.modules.update(saved)  # gym.make resolves the env ids' entry points (strings) anew
    return out


def predict_lockstep(env_id: str, episodes: int, baseline: tuple[Any, Any],
                     max_steps: int | None) -> dict[str, Any]:
    """The baseline's and this tree's ``from_env`` trackers in lockstep, timed side by side.

    ``baseline``: ``(env, tracker)`` of :func:`baseline_policies`; this tree's tracker is
    ``from_env(gym.make(env_id), seed=0)``. Episodes ``reset(seed=k)``; at every step both
    ``predict`` calls are timed (``time.perf_counter`` around each call, the order alternating
    from step to step, so both see the same load), then both envs step with their own action.
    ``identical_actions``: every action the same bits (the trackers then also saw the same
    outputs).
    """
    import gymnasium as gym

    env1 = gym.make(env_id)
    envs = [baseline[0], env1]
    pols = [baseline[1], DeePCTracker.from_env(env1, seed=0)]
    times: list[list[float]] = [[], []]
    same, n_total = True, 0
    for k in range(episodes):
        obs, infos = [], []
        for e, pol in zip(envs, pols, strict=True):
            o, i = e.reset(seed=k)
            pol.reset()
            obs.append(o)
            infos.append(i)
        n = 0
        while True:
            acts: list[Any] = [None, None]
            for m in ((0, 1) if n % 2 == 0 else (1, 0)):
                t0 = time.perf_counter()
                acts[m], _ = pols[m].predict(obs[m], output=infos[m]["output"])
                times[m].append(time.perf_counter() - t0)
            same = same and np.array_equal(np.asarray(acts[0]), np.asarray(acts[1]))
            done = False
            for m in (0, 1):
                obs[m], _r, term, trunc, infos[m] = envs[m].step(acts[m])
                pols[m].observe(infos[m]["applied_action"], infos[m]["output"])
                done = done or term or trunc or bool(infos[m].get("is_success", False))
            n += 1
            if done or (max_steps is not None and n >= max_steps):
                break
        n_total += n
    for e in envs:
        e.close()
    base, ours_t = np.array(times[0]), np.array(times[1])
    return {"steps": n_total, "identical_actions": bool(same),
            "baseline_predict": tail_stats_ms(base), "this_tree_predict": tail_stats_ms(ours_t),
            "ratio_of_medians": float(np.median(ours_t) / np.median(base)),
            "median_of_per_step_ratios": float(np.median(ours_t / base))}
