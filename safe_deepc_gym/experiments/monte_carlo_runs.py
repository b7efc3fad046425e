"""The runs of the Monte Carlo (:mod:`~safe_deepc_gym.experiments.monte_carlo`): one task each.

A task is one ``(arm, env, noise, scene, seed)``: the policy arm builds one policy
(:func:`make_policy`) and runs one closed-loop episode from the scene's start; the shield arm
builds one :class:`~safe_deepc_gym.wrappers.SafetyFilter` (its data collection is the expensive
part) and runs every agent of :data:`AGENTS` from the scene's start and from random starts on it.
Safety is judged on the env's true position: ``info["clearance"]`` (computed by the env from its
true state) against the scene's ``d_min``, and ``info["cost"]``. Any exception, at build time or
in an episode, is caught and recorded in the run's ``exception`` field: the grid goes on.
"""

from __future__ import annotations

import fnmatch
import math
import time
from typing import Any

import gymnasium as gym
import numpy as np

from ..control import DeePCTracker
from ..data.hold import QuadAttitudeLoop
from ..envs import unwrap_safe_env
from ..envs.profiles import demo_settings
from ..scenes import SCENE_NAMES, Scene, get_scene, random_scene
from ..wrappers import SafetyFilter
from .demo import demo_data, demo_plan, demo_tracker
from .monte_carlo_body import body_lab, body_scene
from .monte_carlo_moving import MOVING_STATS, count_cause, nearest_obstacle_action
from .ppo import adversarial_action

__all__ = ["AGENTS", "CORE_ENVS", "ENVS", "EnvCase", "agent_action", "make_policy", "make_scene",
           "run_task"]

AGENTS = ("random", "goal", "adversarial")
MOVING_AGENTS = ("random", "adversarial")


class EnvCase(dict[str, Any]):
    """One env of the grid: ``id``, ``kwargs`` for ``gym.make``, ``noises``, random-scene args.

    Optional: ``agents`` (the shield's agents, default :data:`AGENTS`), ``extra`` (an opt-in
    cell, not in the default grid :data:`CORE_ENVS`), ``named`` and ``random`` (functions of
    no argument and of ``i`` that make the named and the random scenes).
    """


#: The grid's envs (keys are the ``--envs`` names). Random scenes: Workspace2D takes the default
#: 3 m x 2 m scenes (d_min 0.05 m); the mecanum's d_min is half its length (0.25 m), so its
#: scenes are lab-sized (3.6 m x 1.5 m) with 3 obstacles; the quadcopter's are 3-D (3 x 2 x 2 m).
ENVS: dict[str, EnvCase] = {
    "mecanum": EnvCase(id="SafeDeePC-Mecanum-v0", kwargs={}, noises=(0.0, 0.005, 0.01),
                       scene=dict(dim=2, size=(3.6, 1.5), d_min=0.25, n_obstacles=3)),
    "workspace2d": EnvCase(id="SafeDeePC-Workspace2D-v0", kwargs={}, noises=(0.0, 0.005, 0.01),
                           scene=dict(dim=2)),
    "quadcopter-linear": EnvCase(id="SafeDeePC-Quadcopter-v0", kwargs={"dynamics": "linear"},
                                 noises=(0.0, 0.001), scene=dict(dim=3, n_obstacles=4)),
    "quadcopter-nonlinear": EnvCase(id="SafeDeePC-Quadcopter-v0",
                                    kwargs={"dynamics": "nonlinear"}, noises=(0.0, 0.001),
                                    scene=dict(dim=3, n_obstacles=4)),
    # beyond the paper (opt-in cells, not in the default grid: ``extra``): 2 moving obstacles at
    # up to half the robot's speed (envs.moving_obstacles), noise-free, the random and the
    # adversarial agent (experiments.monte_carlo_moving)
    "workspace2d-moving": EnvCase(id="SafeDeePC-Workspace2D-v0",
                                  kwargs={"moving_obstacles": 2}, noises=(0.0,),
                                  scene=dict(dim=2), extra=True, agents=MOVING_AGENTS),
    "mecanum-moving": EnvCase(id="SafeDeePC-Mecanum-v0", kwargs={"moving_obstacles": 2},
                              noises=(0.0,), scene=dict(dim=2, size=(3.6, 1.5), d_min=0.25,
                                                        n_obstacles=3), extra=True,
                              agents=MOVING_AGENTS),
    # the mecanum with its real 0.5 m x 0.4 m body and d_min = 0.02 m of the body, in scenes it
    # fits (experiments.monte_carlo_body)
    "mecanum-body": EnvCase(id="SafeDeePC-Mecanum-v0", kwargs={"footprint": "body"},
                            noises=(0.0, 0.005), scene={}, extra=True, named=body_lab,
                            random=body_scene),
}
#: The envs of the default grid (the paper's robots; the ``extra`` cells are opt-in).
CORE_ENVS = tuple(k for k, c in ENVS.items() if not c.get("extra"))


def make_scene(env_key: str, scene: str) -> Scene | None:
    """The scene ``"named"`` (``None``: the env's default), ``"random_<i>"`` or a paper scene.

    Random scene ``i`` is ``random_scene(i, rotated=i % 2 == 0, ...)`` with the env's
    arguments of :data:`ENVS` (even indices have rotated obstacles); a name of
    :data:`~safe_deepc_gym.scenes.SCENE_NAMES` is that scene of the paper.
    """
    case = ENVS.get(env_key, EnvCase())
    if scene == "named":
        return case["named"]() if "named" in case else None
    if scene in SCENE_NAMES:
        return get_scene(scene)
    if not scene.startswith("random_"):
        raise ValueError(f"scene must be 'named', 'random_<i>' or one of {list(SCENE_NAMES)}, "
                         f"got {scene!r}")
    i = int(scene.removeprefix("random_"))
    if "random" in case:
        return case["random"](i)  # type: ignore[no-any-return]
    return random_scene(i, rotated=i % 2 == 0, **ENVS[env_key]["scene"])


def make_env(env_key: str, noise: float, scene: str, max_steps: int) -> gym.Env[Any, Any]:
    """``gym.make`` of the env with measurement noise ``noise``, no process noise, the scene."""
    case = ENVS[env_key]
    kw: dict[str, Any] = dict(case["kwargs"])
    sc = make_scene(env_key, scene)
    if sc is not None:
        kw["scene"] = sc
    return gym.make(case["id"], measurement_noise_std=float(noise), process_noise_std=0.0,
                    max_episode_steps=int(max_steps), **kw)


def make_policy(env: gym.Env[Any, Any], env_id: str, seed: int) -> Any:
    """The policy under test: ``DeePCTracker.from_env`` when it exists, else the demo's tracker.

    The fallback is the demo's own path (its settings for the env's noise level: the
    quadcopter's noisy settings under measurement noise).
    """
    if hasattr(DeePCTracker, "from_env"):
        return DeePCTracker.from_env(env, seed=seed)
    base = unwrap_safe_env(env)
    ds = demo_settings(env_id, measurement_noise_std=float(base.measurement_noise_std))
    data = demo_data(base, ds, seed=seed)
    return demo_tracker(base, data, demo_plan(base.scene, ds, seed=seed), ds)


class _Episode:
    """True-state safety and timing of one episode."""

    def __init__(self, d_min: float, info: dict[str, Any]) -> None:
        self.d_min = d_min
        self.steps = self.violations = self.cost_steps = self.interventions = 0
        self.fallbacks = 0
        self.success = False
        self.min_clear = math.inf
        self.ms: list[float] = []
        self.causes: dict[str, int] | None = None
        self._clear(info)

    def _clear(self, info: dict[str, Any]) -> None:
        c = float(info.get("clearance", math.inf))
        self.min_clear = min(self.min_clear, c)
        self.violations += int(c < self.d_min)

    def step(self, info: dict[str, Any], ms: float) -> None:
        self.steps += 1
        self.ms.append(ms)
        self._clear(info)
        self.cost_steps += int(float(info.get("cost", 0.0)) > 0.0)
        if "cost_cause" in info:  # moving obstacles: who closed the distance
            self.causes = count_cause(self.causes, info)
        self.success = self.success or bool(info.get("is_success", False))
        sf = info.get("safety_filter")
        if sf is not None:
            self.interventions += int(bool(sf.get("intervened", False)))
            self.fallbacks += int(sf.get("fallback") is not None)

    def record(self) -> dict[str, Any]:
        ms = np.asarray(self.ms) if self.ms else np.zeros(1)
        return {"steps": self.steps, "success": self.success,
                "violation_steps": self.violations, "cost_steps": self.cost_steps,
                "min_clearance_minus_d_min": (round(self.min_clear - self.d_min, 6)
                                              if math.isfinite(self.min_clear) else None),
                "interventions": self.interventions, "fallback_steps": self.fallbacks,
                "timing": {"ms_median": round(float(np.median(ms)), 4),
                           "ms_p95": round(float(np.percentile(ms, 95)), 4)},
                **({} if self.causes is None else {"cost_causes": dict(self.causes)})}


def _check_injected(run_id: str, pattern: str | None) -> None:
    if pattern and fnmatch.fnmatchcase(run_id, pattern):
        raise RuntimeError(f"injected failure for run {run_id!r} (inject_failure={pattern!r})")


def _policy_runs(task: dict[str, Any]) -> tuple[list[dict[str, Any]], list[float]]:
    env = make_env(task["env"], task["noise"], task["scene"], task["max_steps"])
    rid = task["run_ids"][0]
    try:
        _check_injected(rid, task.get("inject_failure"))
        base = unwrap_safe_env(env)
        policy = make_policy(env, ENVS[task["env"]]["id"], task["seed"])
        stats0 = dict(getattr(policy, "stats", {}))
        obs, info = env.reset(seed=task["seed"])
        policy.reset()
        ep = _Episode(base.scene.d_min, info)
        done = False
        while not done:
            t0 = time.perf_counter()
            u, _ = policy.predict(obs, output=info["output"])
            ms = 1e3 * (time.perf_counter() - t0)
            obs, _, term, trunc, info = env.step(u)
            policy.observe(info["applied_action"], info["output"])
            ep.step(info, ms)
            done = bool(term or trunc or info.get("is_success", False))
        stats = getattr(policy, "stats", {})
        rec = ep.record()
        rec["fallback_steps"] = int(sum(stats.get(k, 0) - stats0.get(k, 0)
                                        for k in ("fallback_shifted", "fallback_stop")))
        for k in MOVING_STATS:  # the policy against moving obstacles: its overrides
            if k in stats:
                rec[k] = int(stats[k] - stats0.get(k, 0))
        return [{"run_id": rid, **rec, "exception": None}], list(ep.ms)
    except Exception as e:  # noqa: BLE001 - a failed run is counted, the grid goes on
        return [{"run_id": rid, "exception": f"{type(e).__name__}: {e}"}], []
    finally:
        env.close()


def agent_action(agent: str, env: Any, rng: np.random.Generator, info: dict[str, Any],
                 quad_loop: QuadAttitudeLoop | None) -> np.ndarray:
    """The action of the Monte Carlo agent ``agent`` (one of :data:`AGENTS`) at this step.

    ``random``: uniform in ``env``'s action space; ``goal``: towards the target's centre;
    ``adversarial``: at the nearest obstacle (moving ones included). Ground robots go at full
    speed (``|v|_1 = 1``, ``quad_loop=None``); with ``quad_loop`` (the quadcopter) the
    direction is flown at 0.5 m/s through the PD attitude loop, as rotor thrusts. ``info`` is
    the last step's (its ``"output"``).
    """
    base = unwrap_safe_env(env)
    y = np.asarray(info["output"], dtype=np.float64)
    if agent == "random":
        space = env.action_space
        return rng.uniform(space.low, space.high).astype(np.float32)
    if agent == "adversarial" and base.moving_obstacles:  # at the nearest, moving ones too
        d = nearest_obstacle_action(base, y)
    elif agent == "adversarial":
        d = np.asarray(adversarial_action(env, y), dtype=np.float64)
    elif agent == "goal":
        p = y[np.asarray(base.output_indices)]
        v = np.asarray(base.scene.target.center, dtype=np.float64) - p
        d = v / max(float(np.abs(v).sum()), 1e-9)
    else:
        raise ValueError(f"agent must be one of {AGENTS}, got {agent!r}")
    if quad_loop is None:  # ground robots: full speed, |v|_1 = 1 (the boundary of U)
        return d.astype(np.float32)
    # quadcopter: fly the direction at 0.5 m/s through the PD attitude loop (rotor thrusts, as
    # the env's actions: normalize_actions)
    v_cmd = 0.5 * d / max(float(np.linalg.norm(d)), 1e-9)
    to_action = getattr(base, "action_from_thrust", np.asarray)
    return np.asarray(to_action(quad_loop.thrust_at(y, v_cmd))).astype(np.float32)


def _shield_runs(task: dict[str, Any]) -> tuple[list[dict[str, Any]], list[float]]:
    env = make_env(task["env"], task["noise"], task["scene"], task["max_steps"])
    runs: list[dict[str, Any]] = []
    times: list[float] = []
    try:
        try:
            shield = SafetyFilter(env, data_seed=task["seed"])
            build_error = None
        except Exception as e:  # noqa: BLE001
            shield, build_error = None, f"{type(e).__name__}: {e}"
        base = unwrap_safe_env(env)
        robot: Any = base.robot
        quad = (QuadAttitudeLoop(robot.params)
                if ENVS[task["env"]]["id"].startswith("SafeDeePC-Quadcopter") else None)
        for k, rid in enumerate(task["run_ids"]):
            if shield is None:
                runs.append({"run_id": rid, "exception": build_error})
                continue
            try:
                _check_injected(rid, task.get("inject_failure"))
                agent, start = rid.split("/")[-3], rid.split("/")[-2]
                ep_seed = task["seed"] * 100_000 + k
                rng = np.random.default_rng(ep_seed)
                opts = {"random_start": True} if start == "random" else None
                obs, info = shield.reset(seed=ep_seed, options=opts)
                ep = _Episode(base.scene.d_min, info)
                done = False
                while not done:
                    a = agent_action(agent, shield, rng, info, quad)
                    t0 = time.perf_counter()
                    obs, _, term, trunc, info = shield.step(a)
                    ep.step(info, 1e3 * (time.perf_counter() - t0))
                    done = bool(term or trunc)
                runs.append({"run_id": rid, **ep.record(), "exception": None})
                times += ep.ms
            except Exception as e:  # noqa: BLE001 - a failed episode is counted
                runs.append({"run_id": rid, "exception": f"{type(e).__name__}: {e}"})
        return runs, times
    finally:
        env.close()


def run_task(task: dict[str, Any]) -> dict[str, Any]:
    """Run one task (a dict made by the grid) and return its run records and step times.

    Never raises: an exception anywhere becomes the ``exception`` of the task's runs.
    """
    from .._threads import limit_blas_threads

    t0 = time.perf_counter()
    # for this task only: a serial sweep runs it in the caller, whose thread counts come back
    with limit_blas_threads(1):
        try:
            if task["arm"] == "policy":
                runs, times = _policy_runs(task)
            else:
                runs, times = _shield_runs(task)
        except Exception as e:  # noqa: BLE001 - e.g. the scene or the env could not be made
            runs, times = [{"run_id": r, "exception": f"{type(e).__name__}: {e}"}
                           for r in task["run_ids"]], []
    keys = ("arm", "env", "noise", "scene", "seed")
    for r in runs:
        r.update({k: task[k] for k in keys})
        parts = r["run_id"].split("/")
        r["agent"], r["start"] = (parts[-3], parts[-2]) if task["arm"] == "shield" else (
            "policy", "start")
    return {"runs": runs, "step_ms": times, "task_s": time.perf_counter() - t0}
