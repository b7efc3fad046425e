"""The Monte Carlo cells with moving obstacles: the adversary, cost causes and their bar.

The cells ``workspace2d-moving`` and ``mecanum-moving`` of
:data:`~safe_deepc_gym.experiments.monte_carlo_runs.ENVS` run the shield arm (and the policy
arm: ``DeePCTracker.from_env`` reads the forecast, :mod:`~safe_deepc_gym.control.moving`, and
each run records its ``short_stops``, ``waits`` and ``evasions``) on envs with 2
moving obstacles (``moving_obstacles=2``: at up to half the robot's speed,
:mod:`~safe_deepc_gym.envs.moving_obstacles`). There the adversarial agent drives at full
speed at the nearest obstacle point, moving obstacles included (:func:`nearest_obstacle_action`),
and every episode records its cost steps by cause (:func:`count_cause`):

* ``robot``: the robot's own move brought it closer than ``d_min`` (the env's
  ``info["cost_cause"]``);
* ``obstacle``: an obstacle closed the distance while the robot held still or moved away;
  ``obstacle_recovery`` counts those the shield met in its evading recovery mode;
* ``collision_steps``: steps with ``info["collision"]`` (the bar: none).

:func:`moving_summary` sums them per cell and :func:`moving_bar` checks the issue's bar: 0
collisions noise-free in >= 200 episodes of the random and adversarial agents; for the policy,
0 collisions and 0 exceptions (with its reach rate).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["CAUSES", "MOVING_STATS", "count_cause", "moving_bar", "moving_summary",
           "nearest_obstacle_action"]

CAUSES = ("robot", "obstacle", "obstacle_recovery", "collision_steps")
#: The policy's overrides of its plans against the forecast (``DeePCTracker.stats``), per run.
MOVING_STATS = ("short_stops", "waits", "evasions")


def nearest_obstacle_action(base: Any, output: Any) -> np.ndarray:
    """Full speed (``|u|_1 = 1`` direction) at the nearest static or moving obstacle point."""
    p = np.asarray(output, dtype=np.float64)[np.asarray(base.output_indices)]
    obstacles = [*base.scene.obstacles, *base.moving_obstacles.polytopes()]
    best, target = math.inf, None
    for o in obstacles:
        lo, hi = o.bounds
        q = np.clip(p, lo, hi) if o.is_box else np.asarray(o.project(p), dtype=np.float64)
        d = float(np.linalg.norm(q - p))
        if d < best:
            best, target = d, q
    if target is None:
        return np.zeros(p.size)
    v = target - p
    return v / max(float(np.abs(v).sum()), 1e-9)  # type: ignore[no-any-return]


def count_cause(causes: dict[str, int] | None, info: dict[str, Any]) -> dict[str, int]:
    """``causes`` (None: all zero) with the step of ``info`` counted (see the module doc)."""
    c = dict.fromkeys(CAUSES, 0) if causes is None else causes
    cause = info.get("cost_cause")
    if cause in ("robot", "obstacle"):
        c[cause] += 1
    sf = info.get("safety_filter") or {}
    if cause == "obstacle" and sf.get("status") == "recovery":
        c["obstacle_recovery"] += 1
    c["collision_steps"] += int(bool(info.get("collision", False)))
    return c


def moving_summary(runs: list[dict[str, Any]]) -> dict[str, int] | None:
    """The cost causes of ``runs`` summed (None if no run has any: no moving obstacles)."""
    rs = [r["cost_causes"] for r in runs if r.get("cost_causes") is not None]
    if not rs:
        return None
    return {k: int(sum(r.get(k, 0) for r in rs)) for k in CAUSES}


def moving_bar(runs: list[dict[str, Any]]) -> list[tuple[str, bool, str]]:
    """The moving-obstacle bar lines (none without moving cells): ``(line, met, measured)``."""
    return _shield_bar(runs) + _policy_bar(runs)


def _policy_bar(runs: list[dict[str, Any]]) -> list[tuple[str, bool, str]]:
    """The policy's line: 0 collisions and 0 exceptions; its reach rate and overrides."""
    sel = [r for r in runs if r.get("arm") == "policy" and str(r.get("env", "")).endswith(
        "-moving") and r.get("noise") == 0.0]
    if not sel:
        return []
    ok = [r for r in sel if r.get("exception") is None]
    coll = sum(int((r.get("cost_causes") or {}).get("collision_steps", 0)) for r in ok)
    below = sum(int(r.get("violation_steps", 0)) for r in ok)
    causes = moving_summary(ok) or {}
    reached = sum(bool(r.get("success")) for r in ok)
    over = {k: sum(int(r.get(k, 0)) for r in ok) for k in MOVING_STATS}
    return [("policy (DeePCTracker.from_env), 2 moving obstacles, noise-free: 0 collisions and "
             "0 exceptions",
             coll == 0 and len(ok) == len(sel),
             f"{len(sel)} episodes, reached {reached}, collision steps {coll}, steps below "
             f"d_min {below}, exceptions {len(sel) - len(ok)}; cost steps by cause: robot "
             f"{causes.get('robot', 0)}, obstacle {causes.get('obstacle', 0)}; short stops "
             f"{over['short_stops']}, waits {over['waits']}, evasions {over['evasions']}")]


def _shield_bar(runs: list[dict[str, Any]]) -> list[tuple[str, bool, str]]:
    sel = [r for r in runs if r.get("arm") == "shield" and str(r.get("env", "")).endswith(
        "-moving") and r.get("noise") == 0.0 and r.get("agent") in ("random", "adversarial")]
    if not sel:
        return []
    ok = [r for r in sel if r.get("exception") is None]
    coll = sum(int((r.get("cost_causes") or {}).get("collision_steps", 0)) for r in ok)
    runs_coll = sum(int((r.get("cost_causes") or {}).get("collision_steps", 0)) > 0 for r in ok)
    exc = len(sel) - len(ok)
    causes = moving_summary(ok) or {}
    return [("shield, 2 moving obstacles, noise-free, random + adversarial agents: 0 collisions "
             "and 0 exceptions in >= 200 episodes",
             len(sel) >= 200 and coll == 0 and exc == 0,
             f"{len(sel)} episodes, collision steps {coll} ({runs_coll} episodes), exceptions "
             f"{exc}; cost steps by cause: robot {causes.get('robot', 0)}, obstacle "
             f"{causes.get('obstacle', 0)} (in recovery {causes.get('obstacle_recovery', 0)})")]
