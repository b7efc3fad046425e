"""The SafetyFilter never fails the user: check_env, quadcopter default, recovery, solver
failures and wrong solutions, NaN outputs and actions, ``output_fn`` (issue 11, items 5-6)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.control.qp import QPSolution
from safe_deepc_gym.experiments.ppo import adversarial_action
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene
from safe_deepc_gym.wrappers import SafetyFilter

NOISE_FREE = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}
W2D = "SafeDeePC-Workspace2D-v0"


@pytest.fixture(scope="module")
def w2d() -> SafetyFilter:
    return SafetyFilter(gym.make(W2D, **NOISE_FREE))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(a == b or (a != a and b != b))


# the checker is run on the wrapper on purpose (the shield is what is checked); it notes that
# it would rather see the unwrapped env
@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version:UserWarning")
@pytest.mark.parametrize("env_id", [W2D, "SafeDeePC-Mecanum-v0"])
def test_check_env_passes(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    f = SafetyFilter(gym.make(env_id))
    check_env(f, skip_render_check=True)
    sb3_check_env(f, warn=False)
    t = f.timing.summary()["filter_time"]
    assert t["count"] == f.stats["steps"] > 0 and 0 < t["median"] <= t["p95"] <= t["max"]


def test_identical_seeded_steps_identical_info(w2d: SafetyFilter) -> None:
    g = SafetyFilter(gym.make(W2D, **NOISE_FREE), data=w2d.data)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1, 1, (15, 2))
    infos = []
    for f in (w2d, g):
        _, info0 = f.reset(seed=3)
        infos.append([info0] + [f.step(a)[4] for a in acts])
    for i1, i2 in zip(*infos, strict=True):
        assert "filter_time" not in i1.get("safety_filter", {})
        assert _same(i1, i2)


def test_quadcopter_default_is_hover_and_safe() -> None:
    env = gym.make("SafeDeePC-Quadcopter-v0")
    f = SafetyFilter(env)
    base = env.unwrapped
    # the hover thrust, in the env's action units (0 on the default [-1, 1]^4)
    np.testing.assert_allclose(f.stop_input, base.equilibrium_input)
    np.testing.assert_allclose(base.thrust_from_action(f.stop_input), base.hover_thrust_n)
    lo, hi = base.input_set.bounds
    rng = np.random.default_rng(1)
    agents = {"random": lambda: rng.uniform(lo, hi), "full_thrust": lambda: hi.copy(),
              "no_thrust": lambda: lo.copy()}
    for name, agent in agents.items():
        _, info = f.reset(seed=0)
        for _ in range(30):
            _, _, term, trunc, info = f.step(agent())
            assert info["clearance"] >= base.scene.d_min, name
            assert info["cost"] == 0.0, name
            if term or trunc:
                break
    assert f.stats["internal_errors"] == 0


def _rotated_scene(base: Any) -> Scene:
    sc = base.scene
    c = np.array([1.5, 1.25])
    corners = c + 0.3 * np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
    return Scene(sc.workspace, (Polytope.from_vertices(corners),), sc.start, sc.target, sc.d_min,
                 name="rotated")


@pytest.mark.parametrize("gap", [0.5, -0.5])  # in the margin band; closer than d_min
def test_start_near_a_rotated_obstacle_never_raises(w2d: SafetyFilter, gap: float) -> None:
    base = w2d.unwrapped
    d_min, margin = base.scene.d_min, 0.04
    f = SafetyFilter(gym.make(W2D, **NOISE_FREE), data=w2d.data, margin=margin)
    # on the diagonal face x + y = 1.5 + 1.25 - 0.3 ... at clearance d_min + gap * margin
    n = np.array([-1.0, -1.0]) / np.sqrt(2.0)
    face = np.array([1.35, 1.1])
    start = face + n * (d_min + gap * margin * (1.0 if gap > 0 else d_min / margin))
    scene = _rotated_scene(base)
    if gap > 0:
        _, info = f.reset(seed=0, options={"scene": scene, "start": start})
    else:  # a start the env may refuse: the measured output is there (filter(output=...))
        _, info = f.reset(seed=0, options={"scene": scene, "start": start + 3 * d_min * n})
        u, rec = f.filter(np.zeros(2), output=start)
        assert rec["status"] == "recovery" and f.stats["recovery"] == 1
        assert float(u @ n) > 0.0  # away from the obstacle
        return
    statuses = []
    for _ in range(12):
        _, _, term, trunc, info = f.step(adversarial_action(f, info["output"]))
        statuses.append(info["safety_filter"]["status"])
        if gap > 0:
            assert info["clearance"] >= d_min
        if term or trunc:
            break
    assert f.stats["band_start_sets"] + f.stats["recovery"] >= 1


def _drive_until_qp(f: SafetyFilter) -> dict[str, Any]:
    _, info = f.reset(seed=0)
    for _ in range(30):
        _, _, _, _, info = f.step(adversarial_action(f, info["output"]))
    return info


def test_solver_exception_is_a_counted_fallback(w2d: SafetyFilter,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    info = _drive_until_qp(w2d)

    def boom(h: Any, slack_max: Any = None) -> QPSolution:
        raise RuntimeError("solver crashed")

    monkeypatch.setattr(w2d.certificate, "check", lambda theta, u, h: False)
    monkeypatch.setattr(w2d.filter_qp, "solve", boom)
    before = dict(w2d.stats)
    for _ in range(5):
        _, _, _, _, info = w2d.step(adversarial_action(w2d, info["output"]))
        sf = info["safety_filter"]
        assert sf["status"] == "solver_error" and sf["fallback"] in ("shifted", "stop")
        assert info["cost"] == 0.0
    assert w2d.stats["solver_errors"] > before["solver_errors"]
    assert w2d.stats["qp_failures"] == before["qp_failures"] + 5


def test_wrong_solved_vector_is_not_applied(w2d: SafetyFilter,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    info = _drive_until_qp(w2d)
    nx = w2d.filter_qp.H.shape[0]
    wrong = QPSolution(np.full(nx, 50.0), status="solved", found=True, primal_residual=0.0)
    monkeypatch.setattr(w2d.certificate, "check", lambda theta, u, h: False)
    monkeypatch.setattr(w2d.filter_qp, "solve", lambda h, slack_max=None: wrong)
    before = dict(w2d.stats)
    _, _, _, _, info = w2d.step(adversarial_action(w2d, info["output"]))
    sf = info["safety_filter"]
    assert sf["status"] == "uncertified" and sf["fallback"] is not None
    assert w2d.stats["uncertified_solutions"] > before["uncertified_solutions"]
    assert w2d.stats["solved"] == before["solved"]


class _NanOutput(gym.Wrapper):  # type: ignore[type-arg]
    """Reports a NaN output at the steps in ``bad``."""

    def __init__(self, env: gym.Env, bad: set[int]) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        self.bad, self.t = bad, 0

    def reset(self, **kw: Any) -> Any:
        self.t = 0
        return self.env.reset(**kw)

    def step(self, action: Any) -> Any:
        obs, r, te, tr, info = self.env.step(action)
        self.t += 1
        if self.t in self.bad:
            info["output"] = np.full_like(info["output"], np.nan)
        return obs, r, te, tr, info


def test_nan_output_and_nan_action_are_statuses(w2d: SafetyFilter) -> None:
    f = SafetyFilter(_NanOutput(gym.make(W2D, **NOISE_FREE), {3, 4}), data=w2d.data)
    _, info = f.reset(seed=0)
    statuses = [f.step(np.array([0.5, 0.5]))[4]["safety_filter"]["status"] for _ in range(8)]
    assert statuses[3] == statuses[4] == "invalid_output"
    assert "invalid_output" not in statuses[:3] + statuses[5:]
    assert f.stats["invalid_outputs"] == 2
    u, rec = f.filter(np.array([0.1, 0.0]), output=[np.nan, np.inf])
    assert rec["status"] == "invalid_output"
    np.testing.assert_array_equal(u, f.stop_input)
    _, _, _, _, info = f.step(np.array([np.nan, 0.0]))
    sf = info["safety_filter"]
    assert sf["status"] == "invalid_action" and np.all(np.isfinite(sf["applied"]))
    assert f.stats["invalid_actions"] == 1


class _NoOutputInfo(gym.Wrapper):  # type: ignore[type-arg]
    """Moves ``info["output"]`` to ``info["y"]`` (a user's own naming)."""

    def reset(self, **kw: Any) -> Any:
        obs, info = self.env.reset(**kw)
        info["y"] = info.pop("output")
        return obs, info

    def step(self, action: Any) -> Any:
        obs, r, te, tr, info = self.env.step(action)
        info["y"] = info.pop("output")
        return obs, r, te, tr, info


def test_output_fn_reads_the_output(w2d: SafetyFilter) -> None:
    env = _NoOutputInfo(gym.make(W2D, **NOISE_FREE))
    f = SafetyFilter(env, data=w2d.data, output_fn=lambda obs, info: info["y"])
    f.reset(seed=0)
    for _ in range(5):
        info = f.step(np.array([0.3, 0.2]))[4]
    assert info["safety_filter"]["status"] in ("certified", "solved")


def test_band_start_regains_the_full_margin_before_the_agent_acts(w2d: SafetyFilter) -> None:
    # a start 0.2 margin outside d_min of an obstacle: the band set is active, and the filter
    # plans inside it towards its full-margin part instead of letting the adversarial agent
    # hold the robot in the band (where noise takes it below d_min)
    base = w2d.unwrapped
    d_min, margin = base.scene.d_min, 0.04
    f = SafetyFilter(gym.make(W2D, **NOISE_FREE), data=w2d.data, margin=margin)
    ob = base.scene.obstacles[0]
    V = ob.vertices()
    lo, hi = V.min(axis=0), V.max(axis=0)
    start = np.array([hi[0] + d_min + 0.2 * margin, 0.5 * (lo[1] + hi[1])])
    _, info = f.reset(seed=0, options={"start": start})
    released, statuses = None, []
    for k in range(15):
        _, _, term, trunc, info = f.step(adversarial_action(f, info["output"]))
        statuses.append(info["safety_filter"]["status"])
        assert info["clearance"] >= d_min
        if released is None and not f.sets.in_band_set:
            released = k
        if term or trunc:
            break
    assert f.stats["band_start_sets"] == 1 and statuses[0] == "recovery"
    assert released is not None and released <= 5, statuses
    assert base.scene.clearance(info["output"]) >= d_min + 0.5 * margin


def test_an_obstacle_that_appears_mid_episode_is_kept_clear(w2d: SafetyFilter) -> None:
    # the box appears after step 3 next to the start; the filter drops its active set and grows
    # the next one in the new scene, so the adversarial agent never gets within d_min of it
    ob = Polytope.from_bounds([1.45, 0.1], [1.65, 0.35])
    f = SafetyFilter(gym.make(W2D, appearing_obstacle=(ob, 3), **NOISE_FREE), data=w2d.data)
    d_min = f.unwrapped.scene.d_min
    _, info = f.reset(seed=0, options={"start": [1.2, 0.3]})
    clear = []
    for _ in range(25):
        _, _, term, trunc, info = f.step(adversarial_action(f, info["output"]))
        clear.append(info["clearance"])
        if term or trunc:
            break
    assert f.scene.obstacles[-1] is ob
    assert min(clear) >= d_min - 1e-9, clear


def test_a_margin_larger_than_the_workspace_is_a_clear_error(monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    """A predictor whose held-out error gives an impossible margin: the named error, not a
    PlanningError from deep in the set grower (seen on the noisy quadcopter's thrusts)."""
    import safe_deepc_gym.wrappers.filter_data as fd
    from safe_deepc_gym.wrappers import SafetyFilterError

    monkeypatch.setattr(fd, "data_margin", lambda sigma: 54.0)
    env = gym.make("SafeDeePC-Workspace2D-v0", measurement_noise_std=0.005)
    with pytest.raises(SafetyFilterError, match=r"margin of 54 m, more than half the workspace"):
        SafetyFilter(env, data_seed=0)
