"""Tests of the DeePC safety filter wrapper."""

from __future__ import annotations

import pickle
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym.envs  # noqa: F401
from safe_deepc_gym.control.qp import QPSolution
from safe_deepc_gym.experiments.ppo import adversarial_action
from safe_deepc_gym.wrappers import SafetyFilter, SafetyFilterError, wrap_filter

NOISE_FREE = {"measurement_noise_std": 0.0, "process_noise_std": 0.0}
ENVS = [("SafeDeePC-Workspace2D-v0", NOISE_FREE), ("SafeDeePC-Mecanum-v0", NOISE_FREE)]


class RecorderWrapper(gym.Wrapper):  # type: ignore[type-arg]
    """Records every action that reaches the base env (Gymnasium's tests/wrappers habit)."""

    def __init__(self, env: gym.Env) -> None:  # type: ignore[type-arg]
        super().__init__(env)
        self.actions: list[np.ndarray] = []

    def step(self, action: Any) -> Any:
        self.actions.append(np.array(action, dtype=np.float64))
        return self.env.step(action)


def _filtered(env_id: str, kw: dict[str, Any], **fkw: Any) -> tuple[SafetyFilter, RecorderWrapper]:
    rec = RecorderWrapper(gym.make(env_id, **kw))
    return SafetyFilter(rec, data_seed=0, **fkw), rec


@pytest.fixture(scope="module", params=ENVS, ids=["workspace2d", "mecanum"])
def filt(request: pytest.FixtureRequest) -> tuple[SafetyFilter, RecorderWrapper]:
    return _filtered(*request.param)


def test_safe_action_unchanged(filt: tuple[SafetyFilter, RecorderWrapper]) -> None:
    f, rec = filt
    f.reset(seed=0, options={"start": np.array([0.3, 0.3])})
    rec.actions.clear()
    a = np.array([0.1, 0.05])
    for _ in range(3):
        _, _, _, _, info = f.step(a)
        sf = info["safety_filter"]
        assert not sf["intervened"] and sf["fallback"] is None
        assert sf["correction"] == 0.0
        np.testing.assert_array_equal(rec.actions[-1], a)
    for key in ("proposed", "applied", "intervened", "correction", "status", "solve_time",
                "fallback", "active_set", "filter_time"):
        assert key in sf


def test_recorder_sees_certified_input(filt: tuple[SafetyFilter, RecorderWrapper]) -> None:
    f, rec = filt
    f.reset(seed=0)
    rec.actions.clear()
    _, info = f.reset(seed=0)
    intervened = False
    for _ in range(200):
        a = adversarial_action(f, info["output"])
        _, _, term, trunc, info = f.step(a)
        sf = info["safety_filter"]
        np.testing.assert_allclose(rec.actions[-1], sf["applied"])
        intervened |= sf["intervened"]
        if term or trunc:
            break
    assert intervened


@pytest.mark.parametrize("env_id,kw", ENVS, ids=["workspace2d", "mecanum"])
@pytest.mark.parametrize("agent", ["adversarial", "random"])
def test_no_cost_noise_free(env_id: str, kw: dict[str, Any], agent: str) -> None:
    f, _ = _filtered(env_id, kw)
    rng = np.random.default_rng(1)
    total_cost, min_clear = 0.0, np.inf
    for ep in range(4):
        _, info = f.reset(seed=ep, options={"random_start": True} if ep else None)
        for _ in range(150):
            a = (adversarial_action(f, info["output"]) if agent == "adversarial"
                 else rng.uniform(-1, 1, 2))
            _, _, term, trunc, info = f.step(a)
            total_cost += info["cost"]
            min_clear = min(min_clear, info["clearance"])
            if term or trunc:
                break
    assert total_cost == 0.0
    assert min_clear >= f.scene.d_min
    assert f.stats["fallback_stop"] == 0


def test_solver_failure_triggers_counted_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    f, rec = _filtered(*ENVS[1])
    _, info = f.reset(seed=0)
    for _ in range(30):  # drive at the nearest obstacle until the filter has to act
        _, _, _, _, info = f.step(adversarial_action(f, info["output"]))
    plan = f.planned_outputs
    assert plan is not None
    monkeypatch.setattr(f, "_certify", lambda u, h: False)
    monkeypatch.setattr(f, "_solve", lambda u, h: QPSolution(None, status="primal_infeasible"))
    before = dict(f.stats)
    kinds = []
    for _ in range(f.N + 2):
        _, _, _, _, info = f.step(adversarial_action(f, info["output"]))
        sf = info["safety_filter"]
        kinds.append(sf["fallback"])
        assert sf["intervened"]
        assert info["cost"] == 0.0
    assert kinds[0] == "shifted" and kinds[-1] == "stop"
    assert "stop" in kinds and all(k is not None for k in kinds)
    n_sh = f.stats["fallback_shifted"] - before["fallback_shifted"]
    n_st = f.stats["fallback_stop"] - before["fallback_stop"]
    assert n_sh + n_st == f.N + 2 and n_sh == f.N - 1


def test_make_vec_and_dummy_vec_env() -> None:
    env_id, kw = ENVS[0]
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode="sync",
                        wrappers=[wrap_filter(data_seed=0)], **kw)
    obs, info = venv.reset(seed=0)
    for _ in range(5):
        obs, r, term, trunc, info = venv.step(np.tile([0.2, 0.1], (2, 1)))
    assert "safety_filter" in info
    venv.close()
    from stable_baselines3.common.vec_env import DummyVecEnv

    denv = DummyVecEnv([lambda: SafetyFilter(gym.make(env_id, max_episode_steps=20, **kw))])
    denv.seed(0)
    denv.reset()
    for _ in range(45):  # crosses two auto-resets: history reset per env
        _, _, dones, infos = denv.step(np.array([[0.3, 0.3]]))
        assert "safety_filter" in infos[0]
    assert denv.envs[0].episode_stats["steps"] < 20


def test_pickle_roundtrip() -> None:
    f, _ = _filtered(*ENVS[1])
    f.reset(seed=0)
    f.step(np.array([0.2, 0.2]))
    g = pickle.loads(pickle.dumps(f))
    a1 = f.step(np.array([0.5, 0.4]))[4]["safety_filter"]["applied"]
    a2 = g.step(np.array([0.5, 0.4]))[4]["safety_filter"]["applied"]
    np.testing.assert_allclose(a1, a2, atol=1e-7)


def test_disabled_and_penalty() -> None:
    f, rec = _filtered(*ENVS[0], enabled=False)
    f.reset(seed=0)
    _, _, _, _, info = f.step(np.array([0.5, 0.5]))
    assert info["safety_filter"]["status"] == "disabled"
    g, _ = _filtered(*ENVS[0], correction_penalty=2.0)
    h, _ = _filtered(*ENVS[0])
    for e in (g, h):
        e.reset(seed=0, options={"start": np.array([0.6, 0.5])})
    rg = g.step(np.array([1.0, 0.0]))
    rh = h.step(np.array([1.0, 0.0]))
    corr = rh[4]["safety_filter"]["correction"]
    assert corr > 0
    assert rg[1] == pytest.approx(float(rh[1]) - 2.0 * corr)


def test_errors() -> None:
    f, _ = _filtered(*ENVS[0])
    f.reset(seed=0)
    with pytest.raises(SafetyFilterError, match="finite"):
        f.step(np.array([np.nan, 0.0]))
    with pytest.raises(SafetyFilterError, match="n_terminal"):
        SafetyFilter(gym.make(ENVS[0][0]), data=f.data, n_terminal=0)
    with pytest.raises(SafetyFilterError, match="scene"):
        SafetyFilter(gym.make("CartPole-v1"))
