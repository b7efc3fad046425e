"""Benchmark the DeePC safety filter's per-step overhead; prints JSON.

Mecanum settings of the paper (T_ini = 20, N = 10; the filter's default data length: 200 samples
on the noise-free env, 1000 on the default noisy one), noise-free env and/or the default noisy
env, for three agents: ``goal`` (heads for the target at 0.5 m/s with noise),
``random`` (uniform actions) and ``adversarial`` (full speed at the nearest obstacle). Reported per
agent: the unfiltered env step, the filtered env step (wrapper ``step``) and the filter time
itself (``SafetyFilter.timing.filter_times``: certificate, set growth, QP, bookkeeping), as
median / p95 / max in ms, plus how often the closed-form certificate sufficed. Cost steps are
also split by where the episode started: random starts keep ``d_min`` from every obstacle, but a
start within ``d_min + margin`` lies in the band the filter keeps free for the noise
(``*_cost_steps_band_starts``, ``*_band_start_episodes``).

``step_overhead`` (``--overhead`` runs only this section, the full run includes it): what
``SafetyFilter.step`` costs a user beyond the env step. ``SafetyFilter(TimingWrapper(env))``
with the filter's defaults on ``gym.make("SafeDeePC-Mecanum-v0", measurement_noise_std=0.0)``
and ``0.005``, for the Monte Carlo runs' agents (``random``, ``goal``: full speed at the target,
``adversarial``; ``agent_action`` of :mod:`safe_deepc_gym.experiments.monte_carlo_runs`);
:class:`TimingWrapper` times the bare env step inside each filtered step, and the overhead per
step is ``time(shield.step(a)) - time(env.step)``: count, median, p95, p99 and max in ms (also
of the two times themselves). ``step_overhead.planning_yardstick``: the cvxpy yardstick of
``bench_planning.py`` (:func:`benchlib.yardstick.yardstick`, ~13 ms on a quiet machine), measured
before and after the section in the same run (``median_s``: the mean of the two medians), and
per agent ``planning_yardstick_during``, the same yardstick sampled every 100 steps during the
agent's run (this machine's speed drifts by up to 2x within minutes); ``scaled_median_ms`` /
``scaled_p99_ms`` are the overhead's median and p99 times ``13 ms / planning_yardstick_during``
(``13 ms / median_s`` without it): the issue's bar is on these on a slower or loaded machine.
``step_overhead.cvxpy_yardstick``: the fixed cvxpy DeePC step of ``bench_online.py``
(:func:`benchlib.predict.cvxpy_yardstick`) measured in the same run, kept for comparison with older
runs; ``step_overhead.load_average``: ``os.getloadavg()`` before and after. ``--solver``
applies to the first section only; ``--safe-set homothety`` runs the ``step_overhead`` section with
the paper's homothetic sets (the homothety grower) instead of the filter's default boxes.

Usage::

    python scripts/bench_filter.py [--steps 3000] [--variant noise_free|noisy|both]
        [--solver NAME] [--overhead] [--quick] [--safe-set auto|box|homothety] [--out PATH]

The JSON goes to stdout; a full run (both variants, the default solver, neither ``--quick``
(200 steps per agent) nor ``--overhead``) also writes it to ``docs/results/bench_filter.json``,
other runs only to ``--out PATH``.

BLAS runs single-threaded (set before numpy loads). Numbers depend on the machine's load: the
p95/max columns in particular pick up scheduler preemption on a busy 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, SupportsFloat

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from safe_deepc_gym.envs import unwrap_safe_env  # noqa: E402
from safe_deepc_gym.experiments.monte_carlo_runs import AGENTS, agent_action  # noqa: E402
from safe_deepc_gym.experiments.ppo import adversarial_action  # noqa: E402
from safe_deepc_gym.wrappers import SafetyFilter  # noqa: E402

from benchlib.predict import cvxpy_yardstick  # noqa: E402
from benchlib.report import tail_stats_ms  # noqa: E402
from benchlib.yardstick import (  # noqa: E402
    YARDSTICK_QUIET_S,
    Yardstick,
    yardstick,
    yardstick_sampler,
)

ENV_ID = "SafeDeePC-Mecanum-v0"

#: Measurement noise (m) of the ``step_overhead`` variants.
OVERHEAD_NOISE = {"noise_free": 0.0, "noisy": 0.005}

#: Where a full run also writes its JSON.
RESULTS_JSON = Path(__file__).resolve().parents[1] / "docs" / "results" / "bench_filter.json"


def _stats(t: list[float]) -> dict[str, float]:
    a = np.asarray(t) * 1e3
    return {"median_ms": round(float(np.median(a)), 4),
            "p95_ms": round(float(np.percentile(a, 95)), 4),
            "max_ms": round(float(a.max()), 4), "mean_ms": round(float(a.mean()), 4)}


def _agent(name: str, env: Any, rng: np.random.Generator) -> Any:
    base = env.unwrapped
    c = np.asarray(base.scene.target.center, dtype=np.float64)
    if name == "random":
        return lambda info: rng.uniform(-1, 1, 2)
    if name == "adversarial":
        return lambda info: adversarial_action(env, info["output"])

    def goal(info: dict[str, Any]) -> np.ndarray:
        d = c - info["output"][:2]
        return 0.5 * d / max(float(np.abs(d).sum()), 1e-9) + 0.2 * rng.standard_normal(2)

    return goal


def bench(steps: int, noisy: bool, seed: int = 0, **filter_kwargs: Any) -> dict[str, Any]:
    """Run the benchmark; returns the JSON-safe dict."""
    kw: dict[str, Any] = {} if noisy else {"measurement_noise_std": 0.0,
                                            "process_noise_std": 0.0}
    out: dict[str, Any] = {"env_id": "SafeDeePC-Mecanum-v0", "env_kwargs": kw,
                           "T_ini": 20, "N": 10, "steps_per_agent": steps}
    raw = gym.make("SafeDeePC-Mecanum-v0", **kw)
    t0 = time.perf_counter()
    filt = SafetyFilter(gym.make("SafeDeePC-Mecanum-v0", **kw), T_ini=20, N=10, data_seed=seed,
                        **filter_kwargs)
    out["build_s"] = round(time.perf_counter() - t0, 4)
    out["T_data"] = filt.T_data
    out["solver"] = filt.solver
    out["margin_m"] = filt.margin
    out["model_rank"] = filt.model.rank
    out["soft_margin_max_m"] = filt.soft_margin_max
    # random starts keep d_min from obstacles, but a start closer than d_min + margin is inside
    # the band the filter keeps free for the noise: its cost is reported separately
    band = unwrap_safe_env(raw).scene.d_min + filt.margin
    for name in ("goal", "random", "adversarial"):
        rng = np.random.default_rng(seed)
        res: dict[str, Any] = {}
        before = dict(filt.stats)
        filt.timing.clear()
        for label, env in (("unfiltered_step", raw), ("filtered_step", filt)):
            act = _agent(name, env, np.random.default_rng(seed))
            times: list[float] = []
            cost = 0.0
            band_cost = 0.0  # cost in episodes that start inside the margin band
            band_starts = episodes = 0
            _, info = env.reset(seed=seed, options={"random_start": True})
            in_band = info["clearance"] < band
            for _ in range(steps):
                a = act(info)
                t = time.perf_counter()
                _, _, term, trunc, info = env.step(a)
                times.append(time.perf_counter() - t)
                cost += info["cost"]
                band_cost += info["cost"] * in_band
                if term or trunc:
                    episodes += 1
                    band_starts += int(in_band)
                    _, info = env.reset(seed=int(rng.integers(1 << 30)),
                                        options={"random_start": True})
                    in_band = info["clearance"] < band
            res[label] = _stats(times)
            res[label + "_cost_steps"] = cost
            res[label + "_cost_steps_band_starts"] = band_cost
            res[label + "_episodes"] = episodes
            res[label + "_band_start_episodes"] = band_starts
            if env is filt:  # wall-clock times are on the filter, not in info
                res["filter_time"] = _stats(filt.timing.filter_times)
        res["filter_stats"] = {k: v - before[k] for k, v in filt.stats.items()}
        res["overhead_median_ms"] = round(res["filtered_step"]["median_ms"]
                                          - res["unfiltered_step"]["median_ms"], 4)
        out[name] = res
    st = filt.stats
    out["filter_stats"] = dict(st)
    out["certified_fraction"] = round(st["certified"] / max(st["steps"], 1), 4)
    out["qp_solves"] = int(getattr(filt.filter_qp.backend, "n_solves", 0))
    out["fallback_fraction"] = round((st["fallback_shifted"] + st["fallback_stop"])
                                     / max(st["steps"], 1), 4)
    out["qp_proxsuite_fallbacks"] = int(getattr(filt.filter_qp.backend, "n_fallbacks", 0))
    return out


class TimingWrapper(gym.Wrapper[Any, Any, Any, Any]):
    """Records the wall time of its own ``env.step`` calls (``step_times``, s; never in ``info``).

    Placed directly under the filter (``SafetyFilter(TimingWrapper(env))``) it times the bare
    env step inside ``SafetyFilter.step``.
    """

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        self.step_times: list[float] = []

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the wrapped env and record how long it took."""
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.step_times.append(time.perf_counter() - t0)
        return out


def _tail_stats(t: Any) -> dict[str, float]:
    """:func:`benchlib.report.tail_stats_ms`, rounded to 0.1 us."""
    return {k: round(v, 4) for k, v in tail_stats_ms(t).items()}


def _n_proxqp(shield: SafetyFilter) -> int:
    """Solves the filter's certified solver handed to its ProxQP fallback so far."""
    return int(getattr(shield.filter_qp.backend, "n_fallbacks", 0))


def step_overhead(steps: int, noise: float, seed: int = 0, safe_set: str = "auto"
                  ) -> dict[str, Any]:
    """Per-step cost of ``SafetyFilter.step`` beyond the bare env step (JSON-safe dict).

    ``SafetyFilter(TimingWrapper(gym.make(ENV_ID, measurement_noise_std=noise)))`` with the
    filter's defaults; for every agent of the Monte Carlo runs (``random``, ``goal``,
    ``adversarial``: ``agent_action`` of :mod:`safe_deepc_gym.experiments.monte_carlo_runs`)
    ``steps`` filtered steps from random starts (a new random start when an episode ends). Per
    step: the time of ``shield.step(a)`` and of the one bare env step inside it (the timing
    wrapper's); ``overhead`` is their difference (filter, history, bookkeeping), as count,
    median, p95, p99 and max in ms. ``safe_set`` is the filter's set shape (``"auto"``: its
    default, boxes on the mecanum; ``"homothety"``: the paper's homothetic sets). Per agent
    ``planning_yardstick_during``: the cvxpy yardstick of ``bench_planning.py`` sampled once
    every :data:`YARDSTICK_EVERY` steps between two steps (outside the timed ones), so that it
    sees the machine at the speed the steps ran (absent without cvxpy).
    """
    inner = TimingWrapper(gym.make(ENV_ID, measurement_noise_std=noise))
    t0 = time.perf_counter()
    shield = SafetyFilter(inner, safe_set=safe_set)
    out: dict[str, Any] = {"env_id": ENV_ID, "env_kwargs": {"measurement_noise_std": noise},
                           "filter": "SafetyFilter(env) defaults" if safe_set == "auto"
                           else f"SafetyFilter(env, safe_set={safe_set!r})", "build_s":
                           round(time.perf_counter() - t0, 4), "T_ini": shield.T_ini,
                           "N": shield.N, "T_data": shield.T_data, "solver": shield.solver,
                           "margin_m": shield.margin, "steps_per_agent": steps}
    for agent in AGENTS:
        rng = np.random.default_rng(seed)
        before = dict(shield.stats)
        fb0 = _n_proxqp(shield)
        _, info = shield.reset(seed=seed, options={"random_start": True})
        inner.step_times.clear()
        shield_t: list[float] = []
        episodes = 0
        sampler = _sampler()
        for k in range(steps):
            if sampler is not None and k % YARDSTICK_EVERY == 0:
                sampler.sample()
            a = agent_action(agent, shield, rng, info, None)
            n0 = len(inner.step_times)
            t = time.perf_counter()
            _, _, term, trunc, info = shield.step(a)
            shield_t.append(time.perf_counter() - t)
            if len(inner.step_times) != n0 + 1:
                raise RuntimeError(f"SafetyFilter.step made {len(inner.step_times) - n0} env "
                                   "steps, expected 1")
            if term or trunc:
                episodes += 1
                _, info = shield.reset(seed=int(rng.integers(1 << 30)),
                                       options={"random_start": True})
        env_t = inner.step_times[-steps:]
        out[agent] = {"overhead": _tail_stats(np.subtract(shield_t, env_t)),
                      "filter_step": _tail_stats(shield_t), "env_step": _tail_stats(env_t),
                      "episodes_ended": episodes,
                      "qp_proxqp_fallbacks": _n_proxqp(shield) - fb0,
                      "filter_stats": {k: v - before[k] for k, v in shield.stats.items()}}
        if sampler is not None:
            during = sampler.result(f"sampled every {YARDSTICK_EVERY} steps, between the steps")
            during.pop("samples_s")
            out[agent]["planning_yardstick_during"] = during
    shield.close()
    return out


def _guarded(func: Callable[[], Any]) -> Any:
    """``func()``, or ``{"error": ...}`` if it cannot run (cvxpy missing: the overhead stands)."""
    try:
        return func()
    except Exception as e:  # noqa: BLE001
        return {"error": repr(e)}


def _yardstick() -> dict[str, Any]:
    """The fixed cvxpy DeePC step of ``bench_online.py`` (same run: scales absolute times)."""
    return _guarded(cvxpy_yardstick)  # type: ignore[no-any-return]


#: Filtered steps per sample of the yardstick taken during an agent's run.
YARDSTICK_EVERY = 100


def _sampler() -> Yardstick | None:
    """:func:`benchlib.yardstick.yardstick_sampler` (``None`` if it cannot run)."""
    s = _guarded(yardstick_sampler)
    return None if isinstance(s, dict) else s  # type: ignore[no-any-return]


def _planning_yardstick() -> dict[str, Any]:
    """The planning yardstick (:func:`benchlib.yardstick.yardstick`) in this run."""
    return _guarded(yardstick)  # type: ignore[no-any-return]


def _scale_overhead(section: dict[str, Any], before: dict[str, Any],
                    after: dict[str, Any]) -> None:
    """Add ``planning_yardstick`` and every agent's scaled overhead to ``section`` (in place)."""
    quiet = YARDSTICK_QUIET_S
    runs = [y["median_s"] for y in (before, after) if "median_s" in y]
    ys: dict[str, Any] = {"before": before, "after": after,
                          "what": "bench_planning.yardstick() before and after the section; "
                                  "median_s: the mean of their medians",
                          "quiet_machine_s": quiet}
    if runs:
        ys["median_s"] = float(np.mean(runs))
        ys["scale_to_quiet_machine"] = quiet / ys["median_s"]
    section["planning_yardstick"] = ys
    scale = ys.get("scale_to_quiet_machine")
    if scale is None:
        return
    for v in section.values():
        if not isinstance(v, dict) or "env_id" not in v:
            continue
        for agent in AGENTS:
            if agent in v:
                o = v[agent]["overhead"]
                during = v[agent].get("planning_yardstick_during", {}).get("median_s")
                k = quiet / during if during else scale
                v[agent]["scaled_median_ms"] = round(o["median_ms"] * k, 4)
                v[agent]["scaled_p99_ms"] = round(o["p99_ms"] * k, 4)


def main(argv: list[str] | None = None) -> int:
    """Command line entry point."""
    p = argparse.ArgumentParser(description="safety-filter overhead benchmark (JSON)")
    p.add_argument("--steps", type=int, default=None,
                   help="steps per agent (default 3000, --quick 200)")
    p.add_argument("--variant", choices=("noise_free", "noisy", "both"), default="both",
                   help="noise-free mecanum, the default (noisy) one, or both")
    p.add_argument("--solver", default=None, help="SafetyFilter solver (default: its default)")
    p.add_argument("--overhead", action="store_true",
                   help="only the step_overhead section (the full run includes it)")
    p.add_argument("--quick", action="store_true", help="200 steps per agent")
    p.add_argument("--safe-set", choices=("auto", "box", "homothety"), default="auto",
                   help="the filter's set shape in the step_overhead section (default: its own)")
    p.add_argument("--out", default=None,
                   help=f"also write the JSON here (default: {RESULTS_JSON} for a full run, "
                        "nothing for --quick / --overhead / one variant / --solver; '-': "
                        "nowhere)")
    a = p.parse_args(argv)
    steps = a.steps if a.steps is not None else (200 if a.quick else 3000)
    fkw = {} if a.solver is None else {"solver": a.solver}
    variants = [v for v in ("noise_free", "noisy") if a.variant in (v, "both")]
    res: dict[str, Any] = {} if a.overhead else {v: bench(steps, v == "noisy", **fkw)
                                                 for v in variants}
    load0 = os.getloadavg()
    ys0 = _planning_yardstick()
    res["step_overhead"] = {v: step_overhead(steps, OVERHEAD_NOISE[v], safe_set=a.safe_set)
                            for v in variants}
    _scale_overhead(res["step_overhead"], ys0, _planning_yardstick())
    res["step_overhead"]["cvxpy_yardstick"] = _yardstick()
    res["step_overhead"]["load_average"] = {
        "start": [round(v, 2) for v in load0], "end": [round(v, 2) for v in os.getloadavg()],
        "cpus": os.cpu_count(),
        "what": "os.getloadavg() (1, 5, 15 min) before and after the section"}
    text = json.dumps(res, indent=1)
    print(text)
    full = not (a.quick or a.overhead or a.solver is not None or a.variant != "both"
                or a.safe_set != "auto")
    path = (RESULTS_JSON if full else None) if a.out is None else (
        None if a.out == "-" else Path(a.out))
    if path is not None:
        path.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
