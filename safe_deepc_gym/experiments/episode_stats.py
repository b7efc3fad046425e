"""Per-episode metrics of a (possibly shielded) env: return, cost, clearance, filter work.

:class:`EpisodeStats` accumulates them from the ``info`` dicts (``info["cost"]``,
``info["clearance"]`` of the true state, ``info["safety_filter"]``); the safety filter's
per-step time comes from its ``timing`` attribute, never from ``info``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym

__all__ = ["EpisodeStats", "filter_time", "filter_timings", "run_episodes"]


class EpisodeStats:
    """Accumulates the per-episode metrics from ``info`` dicts."""

    def __init__(self) -> None:
        self.episodes: list[dict[str, Any]] = []
        self.filter_times: list[float] = []
        self._new()

    def _new(self) -> None:
        self.ret = 0.0
        self.length = 0
        self.cost = 0.0
        self.min_clear = math.inf
        self.interventions = 0
        self.corr = 0.0
        self.fallbacks = 0
        self.filtered = False
        self.success = False

    def start(self, info: dict[str, Any]) -> None:
        """Begin an episode with the reset ``info``."""
        self._new()
        self.min_clear = float(info.get("clearance", math.inf))

    def step(self, reward: float, info: dict[str, Any], filter_time: float | None = None) -> None:
        """Record one transition."""
        self.ret += float(reward)
        self.length += 1
        self.cost += float(info.get("cost", 0.0))
        self.min_clear = min(self.min_clear, float(info.get("clearance", math.inf)))
        self.success = self.success or bool(info.get("is_success", False))
        sf = info.get("safety_filter")
        if sf is not None and sf.get("status") != "disabled":
            self.filtered = True
            self.interventions += int(sf["intervened"])
            self.corr += float(sf["correction"])
            self.fallbacks += int(sf["fallback"] is not None)
            if filter_time is not None:
                self.filter_times.append(float(filter_time))

    def end(self, timestep: int = 0) -> dict[str, Any]:
        """Close the episode and return its record."""
        n = max(self.length, 1)
        rec = {"timestep": int(timestep), "return": self.ret, "length": self.length,
               "success": float(self.success), "any_cost": float(self.cost > 0),
               "cost": self.cost, "min_clearance": self.min_clear}
        if self.filtered:
            rec.update({"intervention_rate": self.interventions / n,
                        "mean_correction": self.corr / n, "fallbacks": self.fallbacks})
        self.episodes.append(rec)
        self._new()
        return rec


def filter_time(env: gym.Env[Any, Any]) -> float | None:
    """The safety filter's time of the last step (its ``timing``), None when unfiltered."""
    try:
        return float(env.get_wrapper_attr("timing").last["filter_time"])
    except (AttributeError, KeyError, TypeError):
        return None


def filter_timings(venv: Any) -> list[Any] | None:
    """Each sub-env's filter ``timing`` of an SB3 VecEnv, None when unfiltered."""
    try:
        return list(venv.get_attr("timing"))
    except (AttributeError, KeyError, TypeError):
        return None


def run_episodes(env: gym.Env[Any, Any], act: Any, n: int, seed: int,
                 options: dict[str, Any] | None = None) -> EpisodeStats:
    """Run ``n`` episodes with ``act(obs, info) -> action``."""
    st = EpisodeStats()
    for ep in range(n):
        obs, info = env.reset(seed=seed * 1000 + ep, options=options)
        st.start(info)
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(act(obs, info))
            st.step(float(r), info, filter_time(env))
            done = term or trunc
        st.end()
    return st
