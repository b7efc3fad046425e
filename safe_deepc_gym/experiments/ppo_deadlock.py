"""The eval-under-shield deadlock: its detector and a goal-directed tie-break remedy.

A policy trained without the shield may propose, near an obstacle, an input pointing into it;
the shield's minimally invasive projection (:class:`~safe_deepc_gym.wrappers.SafetyFilter`,
``min ||u - u_p||`` over the certified inputs) then returns the input on the boundary of the
certified set closest to the proposal. When the proposal is (nearly) normal to that boundary,
the closest certified input has (nearly) no tangential component: the robot is held at the
``d_min`` boundary and the deterministic policy, seeing the same state, proposes the same input
again: a fixed point with zero progress.

:class:`DeadlockProbe` classifies an episode as *deadlocked* when it ends by the time limit
(no success, no termination) and over its last ``window`` steps the shield intervened on at
least ``min_intervention`` of them while the position moved less than ``max_motion`` metres,
within ``boundary_band`` metres of ``d_min``. It records why: the mean cosine between the
proposal and the direction to the nearest obstacle point (1: straight into it) and the mean
ratio ``|applied| / |proposed|`` (0: the projection stops the robot).

:class:`GoalTieBreak` is the remedy tried: the projection objective with a goal-directed
regulariser, ``min ||u_0 - u_p||^2 + w ||u_0 - u_g||^2`` (``u_g``: full speed toward the target
centre within the action box). The projection onto a convex set is unique, so a pure
lexicographic tie-break among equally close inputs would never act; the small weight ``w``
breaks the near-tie between "stop" and "slide along the boundary". Since
``||u - a||^2 + w ||u - b||^2 = (1 + w) ||u - (a + w b) / (1 + w)||^2 + const``, this objective
(on the first input, the only one of the filter's cost that involves the proposal) equals the
unchanged shield applied to the blended proposal ``(u_p + w u_g) / (1 + w)``; the wrapper
therefore sits outside the shield (no change to :mod:`safe_deepc_gym.wrappers`) and blends only
on the steps after the shield intervened, so a policy the shield leaves alone is never changed.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from ..envs import unwrap_safe_env

__all__ = ["DeadlockProbe", "GoalTieBreak", "greedy_action", "nearest_obstacle_direction"]


def nearest_obstacle_direction(env: gym.Env[Any, Any], position: np.ndarray) -> np.ndarray:
    """Unit vector from ``position`` to the nearest obstacle point (zeros without obstacles)."""
    base = unwrap_safe_env(env)
    p = np.asarray(position, dtype=np.float64)
    best, v = math.inf, np.zeros_like(p)
    for o in base.scene.obstacles:
        q = np.asarray(o.project(p), dtype=np.float64)
        d = float(np.linalg.norm(q - p))
        if d < best:
            best, v = d, q - p
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _goal_action(env: gym.Env[Any, Any], obs: Any) -> np.ndarray:
    """Full speed toward the target centre inside the action box (the tie-break's ``u_g``).

    The direction is the observation's last entries, ``target centre - measured position``
    (the layout of the ``SafeDeePC-*`` ground robots).
    """
    n = len(unwrap_safe_env(env).output_indices)
    d = np.asarray(obs, dtype=np.float64).ravel()[-n:]
    space = env.action_space
    high = np.asarray(getattr(space, "high", np.ones_like(d)), dtype=np.float64)
    m = float(np.max(np.abs(d) / high)) if d.size else 0.0
    return (d / m if m > 0 else d).astype(np.float32)


class GoalTieBreak(gym.Wrapper[Any, Any, Any, Any]):
    """Re-aim the proposal after a shield intervention (module docstring).

    Parameters
    ----------
    env : gymnasium.Env
        A :class:`~safe_deepc_gym.wrappers.SafetyFilter`-wrapped env (its ``info`` carries
        ``"safety_filter"`` and ``"output"``) with 2-D positions for ``mode="tangent"``.
    weight : float
        ``w > 0``, the weight of the tie-break term relative to the proposal's.
    mode : {"goal", "tangent"}
        ``"goal"``: ``(u_p + w u_g) / (1 + w)`` (the goal-regularised projection).
        ``"tangent"``: boundary following (the Bug algorithms' rule): the proposal's component
        into the nearest obstacle (which the shield removes anyway) is dropped and ``w``
        times full speed along the obstacle's tangent is added, on the side toward the target
        (kept for the episode once chosen, counter-clockwise when the target is straight
        behind the obstacle). It also breaks the tie the goal term cannot: the target
        straight behind the obstacle, where ``u_g`` itself points into it.
    """

    def __init__(self, env: gym.Env[Any, Any], weight: float = 0.5, mode: str = "goal") -> None:
        super().__init__(env)
        w = float(weight)
        if not math.isfinite(w) or w <= 0:
            raise ValueError(f"weight must be finite and > 0, got {weight!r}")
        if mode not in ("goal", "tangent"):
            raise ValueError(f"mode must be 'goal' or 'tangent', got {mode!r}")
        self._pos_idx = np.asarray(unwrap_safe_env(env).output_indices, dtype=np.intp)
        if mode == "tangent" and self._pos_idx.size != 2:
            raise ValueError(f"mode='tangent' needs 2-D positions, got {self._pos_idx.size}-D")
        self.weight, self.mode = w, mode
        self._last_intervened = False
        self._obs: Any = None
        self._p = np.zeros(self._pos_idx.size)
        self._side = 0.0
        self.blended_steps = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        """Reset; no blending on the first step."""
        obs, info = self.env.reset(**kwargs)
        self._last_intervened = False
        self._obs, self._side = obs, 0.0
        self._p = np.asarray(info["output"], dtype=np.float64)[self._pos_idx]
        return obs, info

    def _blend(self, a: np.ndarray) -> np.ndarray:
        g = _goal_action(self.env, self._obs).astype(np.float64)
        if self.mode == "goal":
            return (a + self.weight * g) / (1.0 + self.weight)
        n = nearest_obstacle_direction(self.env, self._p)
        t = np.array([-n[1], n[0]])
        if self._side == 0.0:
            tg = float(t @ g)
            self._side = 1.0 if tg >= -1e-6 * float(np.linalg.norm(g)) else -1.0
        space = self.env.action_space
        high = np.asarray(getattr(space, "high", np.ones(2)), dtype=np.float64)
        out = a - max(float(a @ n), 0.0) * n + self.weight * self._side * t * float(high.min())
        return np.clip(out, -high, high)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Re-aim ``action`` if the shield intervened on the previous step, then step."""
        a = np.asarray(action, dtype=np.float64).ravel()
        blended = self._last_intervened and bool(np.all(np.isfinite(a)))
        if blended:
            a = self._blend(a)
            self.blended_steps += 1
        obs, r, term, trunc, info = self.env.step(a.astype(np.float32))
        sf = info.get("safety_filter") or {}
        self._last_intervened = bool(sf.get("intervened", False))
        self._obs = obs
        self._p = np.asarray(info["output"], dtype=np.float64)[self._pos_idx]
        info["tie_break"] = blended
        return obs, r, term, trunc, info


def greedy_action(env: gym.Env[Any, Any], obs: Any) -> np.ndarray:
    """The greedy goal agent: full speed straight at the target centre."""
    return _goal_action(env, obs)


class DeadlockProbe:
    """Per-episode deadlock classification from the step ``info`` (module docstring)."""

    def __init__(self, env: gym.Env[Any, Any], *, window: int = 50, max_motion: float = 0.05,
                 min_intervention: float = 0.8, boundary_band: float = 0.05) -> None:
        self.env = env
        base = unwrap_safe_env(env)
        self._pos_idx = np.asarray(base.output_indices, dtype=np.intp)
        self.d_min = float(base.scene.d_min)
        self.window, self.max_motion = int(window), float(max_motion)
        self.min_intervention, self.boundary_band = float(min_intervention), float(boundary_band)
        self._steps: deque[tuple[np.ndarray, bool, np.ndarray, np.ndarray, float]] = deque(
            maxlen=window)

    def start(self) -> None:
        """Begin an episode."""
        self._steps.clear()

    def step(self, info: dict[str, Any]) -> None:
        """Record one transition (``info`` of a shielded step; others are ignored)."""
        sf = info.get("safety_filter")
        if sf is None:
            return
        p = np.asarray(info["output"], dtype=np.float64)[self._pos_idx]
        self._steps.append((p, bool(sf["intervened"]), np.asarray(sf["proposed"]),
                            np.asarray(sf["applied"]), float(info["clearance"])))

    def _why(self) -> tuple[float, float]:
        """Mean cosine (proposal, nearest obstacle direction) and mean |applied| / |proposed|."""
        cos, ratio = [], []
        for p, _, up, ua, _ in self._steps:
            n_up = float(np.linalg.norm(up))
            if n_up > 0:
                cos.append(float(up @ nearest_obstacle_direction(self.env, p)) / n_up)
                ratio.append(float(np.linalg.norm(ua)) / n_up)
        return (float(np.mean(cos)) if cos else 0.0, float(np.mean(ratio)) if ratio else 1.0)

    def end(self, record: dict[str, Any], terminated: bool) -> dict[str, Any]:
        """Add ``deadlock`` (0/1) and, when deadlocked, ``deadlock_cos`` / ``deadlock_ratio``."""
        s = list(self._steps)
        dead = False
        if s and not terminated and not record.get("success") and len(s) == self.window:
            motion = float(np.linalg.norm(s[-1][0] - s[0][0]))
            frac = float(np.mean([x[1] for x in s]))
            near = s[-1][4] <= self.d_min + self.boundary_band
            dead = motion < self.max_motion and frac >= self.min_intervention and near
        record["deadlock"] = float(dead)
        if dead:
            record["deadlock_cos"], record["deadlock_ratio"] = self._why()
        return record
