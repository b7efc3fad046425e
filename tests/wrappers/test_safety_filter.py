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
    for key in ("proposed", "applied", "intervened", "correction", "status", "fallback",
                "active_set"):
        assert key in sf
    assert "filter_time" not in sf and "solve_time" not in sf  # wall-clock: f.timing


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
    monkeypatch.setattr(f.certificate, "check", lambda theta, u, h: False)
    monkeypatch.setattr(f.filter_qp, "solve",
                        lambda h, slack_max=None: QPSolution(None, status="primal_infeasible"))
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
    with pytest.raises(SafetyFilterError, match="2 numbers"):
        f.step(np.array([0.0, 0.0, 0.0]))
    with pytest.raises(SafetyFilterError, match="n_terminal"):
        SafetyFilter(gym.make(ENVS[0][0]), data=f.data, n_terminal=0)
    with pytest.raises(SafetyFilterError, match="scene"):
        SafetyFilter(gym.make("CartPole-v1"))


def _history_is_rest_at(f: SafetyFilter, y: np.ndarray) -> bool:
    """The filter's initial trajectory is 'at rest at y' (the state right after a reset)."""
    nu = f.n_u * f.T_ini
    theta = f.initial_trajectory
    return bool(np.allclose(theta[nu:], np.tile(y, f.T_ini))
                and np.allclose(theta[:nu], np.tile(f.stop_input, f.T_ini)))


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_make_vec_auto_reset_resets_each_history(mode: str) -> None:
    env_id, kw = ENVS[0]
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode, max_episode_steps=7,
                        wrappers=[wrap_filter(data_seed=0)], **kw)
    venv.reset(seed=[0, 1])
    ends, filtered = 0, 0
    for _ in range(20):
        _, _, term, trunc, info = venv.step(np.tile([0.3, 0.2], (2, 1)))
        ends += int(np.sum(term | trunc))
        filtered += int("safety_filter" in info)  # not on the (joint) auto-reset steps
        if mode == "sync":
            for f in venv.envs:
                assert f.episode_stats["steps"] <= 7  # per-env counters restart with the episode
    assert ends >= 4 and filtered >= 17
    if mode == "sync":  # after the next-step auto-reset the history is the new start at rest
        for _ in range(8):
            _, _, term, trunc, _ = venv.step(np.zeros((2, 2)))
            if np.all(term | trunc):
                break
        assert np.all(term | trunc)
        _, _, _, _, info = venv.step(np.zeros((2, 2)))  # the auto-reset step
        for i, f in enumerate(venv.envs):
            assert _history_is_rest_at(f, info["output"][i])
            assert f.episode_stats["steps"] == 0
    venv.close()


def test_sb3_subproc_vec_env_and_auto_reset() -> None:
    from stable_baselines3.common.vec_env import SubprocVecEnv

    env_id, kw = ENVS[0]

    def make() -> gym.Env:  # type: ignore[type-arg]
        return SafetyFilter(gym.make(env_id, max_episode_steps=10, **kw), data_seed=0)

    venv = SubprocVecEnv([make, make], start_method="fork")
    venv.seed(0)
    venv.reset()
    n_done = 0
    for _ in range(25):
        _, _, dones, infos = venv.step(np.tile([0.3, 0.3], (2, 1)))
        n_done += int(dones.sum())
        assert all("safety_filter" in i for i in infos)
    assert n_done >= 4
    steps = venv.get_attr("episode_stats")
    assert all(s["steps"] <= 10 for s in steps)
    venv.env_method("reset")
    assert all(s["steps"] == 0 for s in venv.get_attr("episode_stats"))
    venv.set_attr("filter_enabled", False)  # the "train unfiltered, evaluate filtered" switch
    _, _, _, infos = venv.step(np.tile([0.3, 0.3], (2, 1)))
    assert all(i["safety_filter"]["status"] == "disabled" for i in infos)
    venv.close()


# SB3's progress bar uses tqdm.rich, which tqdm labels experimental
@pytest.mark.filterwarnings("ignore:rich is experimental/alpha")
def test_sb3_progress_bar_callbacks_and_eval_callback(tmp_path: Any) -> None:
    import importlib.util

    # SB3's progress bar needs tqdm and rich (stable-baselines3[extra]); without them the
    # callbacks are still tested
    bar = all(importlib.util.find_spec(m) is not None for m in ("tqdm", "rich"))
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CallbackList,
        CheckpointCallback,
        EvalCallback,
    )
    from stable_baselines3.common.monitor import Monitor

    env_id, kw = ENVS[0]
    env = Monitor(SafetyFilter(gym.make(env_id, max_episode_steps=40, **kw), data_seed=0))
    eval_env = Monitor(SafetyFilter(gym.make(env_id, max_episode_steps=40, **kw), data_seed=1))

    class Seen(BaseCallback):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            self.filtered = 0

        def _on_step(self) -> bool:
            self.filtered += sum("safety_filter" in i for i in self.locals["infos"])
            return True

    seen = Seen()
    ev = EvalCallback(eval_env, eval_freq=64, n_eval_episodes=2, deterministic=True,
                      best_model_save_path=str(tmp_path), log_path=str(tmp_path), verbose=0)
    ck = CheckpointCallback(save_freq=128, save_path=str(tmp_path), name_prefix="ppo")
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu",
                verbose=0)
    model.learn(total_timesteps=128, progress_bar=bar, callback=CallbackList([seen, ev, ck]))
    assert seen.filtered == 128
    assert ev.n_calls == 128 and len(ev.evaluations_results) == 2
    assert np.all(np.isfinite(ev.evaluations_results))
    assert (tmp_path / "evaluations.npz").exists() and (tmp_path / "best_model.zip").exists()
    assert list(tmp_path.glob("ppo_128_steps.zip"))
    model2 = PPO.load(tmp_path / "best_model.zip", env=env)  # the filtered env re-attaches
    obs, _ = env.reset(seed=3)
    a, _ = model2.predict(obs, deterministic=True)
    _, _, _, _, info = env.step(a)
    assert "safety_filter" in info


def test_pickle_restores_history_and_set() -> None:
    f, _ = _filtered(*ENVS[1])
    _, info = f.reset(seed=0)
    for _ in range(15):
        _, _, _, _, info = f.step(adversarial_action(f, info["output"]))
    g = pickle.loads(pickle.dumps(f))
    np.testing.assert_array_equal(g.initial_trajectory, f.initial_trajectory)
    assert g.active_safe_set is not None and f.active_safe_set is not None
    np.testing.assert_array_equal(g.active_safe_set.b, f.active_safe_set.b)
    for _ in range(5):
        a = adversarial_action(f, info["output"])
        i1 = f.step(a)[4]
        i2 = g.step(a)[4]
        np.testing.assert_allclose(i1["safety_filter"]["applied"], i2["safety_filter"]["applied"],
                                   atol=1e-7)
        info = i1


def test_default_data_length_follows_noise() -> None:
    from safe_deepc_gym.wrappers.safety_filter import default_data_length

    assert default_data_length(0.0) == 200
    assert default_data_length(0.005) == 1000
    f, _ = _filtered(*ENVS[0])
    assert f.T_data == 200 and f.data.T == 200
    with pytest.raises(SafetyFilterError, match="T_data"):
        SafetyFilter(gym.make(ENVS[0][0], **NOISE_FREE), T_data=0)


def test_start_inside_the_margin_band_is_not_a_stuck_stop() -> None:
    # obstacle 0 of mecanum_lab spans x in [0.6, 0.9], y in [0, 0.6]; d_min = 0.25: start 1 cm
    # outside d_min, with a 5 cm margin (no set with the full margin contains the start)
    f, rec = _filtered(*ENVS[1], margin=0.05)
    start = np.array([0.6 - 0.26, 0.3])
    assert f.scene.d_min <= f.scene.clearance(start) < f.scene.d_min + f.margin
    _, info = f.reset(seed=0, options={"start": start})
    for _ in range(15):
        _, _, _, _, info = f.step(np.array([-0.3, 0.0]))  # away from the obstacle
        assert info["cost"] == 0.0
    assert f.stats["fallback_stop"] == 0 and f.stats["band_start_sets"] == 1
    assert info["output"][0] < start[0] - 0.05  # it moved
    _, info = f.reset(seed=0, options={"start": start})
    for _ in range(40):  # and towards it: held off d_min
        _, _, _, _, info = f.step(np.array([0.5, 0.0]))
        assert info["cost"] == 0.0


@pytest.mark.parametrize("soft", [True, False])
def test_soft_margin_recovers_from_the_band_with_hard_d_min(soft: bool) -> None:
    # the measured output lies 1 cm outside the margin-tightened set (as after a noise spike):
    # the tightened QP is infeasible; the soft margin widens the facets by s <= s_max instead
    f, _ = _filtered(*ENVS[1], margin=0.05, soft_margin=soft)
    _, info = f.reset(seed=0)
    for _ in range(5):
        _, _, _, _, info = f.step(np.zeros(2))
    p = info["output"][list(f.output_indices)]
    qp = f.filter_qp
    F = qp.F
    h = F @ p - 0.01  # every facet 1 cm inside p
    u_p = np.array([0.2, 0.1])
    qp.prepare(f.initial_trajectory, u_p)
    sol = qp.solve(h)
    if not soft:
        assert f.soft_margin_max == 0.0
        assert not sol.is_optimal(f.primal_tol)
        return
    assert f.soft_margin_max == pytest.approx((0.05 - 1e-3) / np.sqrt(2))
    assert sol.is_optimal(f.primal_tol) and sol.x is not None
    s = qp.slack(sol.x)
    assert s == float(sol.x[-1])
    assert 0.0 < s <= f.soft_margin_max + 1e-9
    _, y = qp.plan(f.initial_trajectory, sol.x)
    # independent check of the hard constraint: every constrained output within the widened set
    viol = (y[: f.N - f.n_terminal] @ F.T - h).max()
    assert viol <= s + 1e-7
    assert viol <= f.soft_margin_max + 1e-7


def test_certified_proposal_is_the_qp_solution_too() -> None:
    f, _ = _filtered(*ENVS[1])
    _, info = f.reset(seed=0, options={"start": np.array([0.3, 0.3])})
    for _ in range(3):
        _, _, _, _, info = f.step(np.array([0.1, 0.05]))
    u_p = np.array([0.1, 0.05])
    h = info["safety_filter"]["safe_set_h"]
    assert h is not None and info["safety_filter"]["status"] == "certified"
    theta = f.initial_trajectory
    assert f.certificate.check(theta, u_p, h)
    u_c, y_c = f.certificate.plan(theta, u_p)
    np.testing.assert_array_equal(u_c[0], u_p)
    np.testing.assert_array_equal(u_c[f.N - f.n_terminal:], 0.0)  # the stop input at the end
    assert np.all(y_c[: f.N - f.n_terminal] @ f.filter_qp.F.T <= h + 1e-9)
    qp = f.filter_qp
    qp.prepare(theta, u_p)
    sol = qp.solve(h)
    assert sol.is_optimal(f.primal_tol) and sol.x is not None
    np.testing.assert_allclose(qp.first_input(sol.x), u_p, atol=1e-6)
    assert qp.backend is not None and qp.solver == f.solver == "daqp"


def test_filter_qp_solve_needs_prepare() -> None:
    from safe_deepc_gym.control.filter_qp import FilterQP

    f, _ = _filtered(*ENVS[0])
    qp = FilterQP(f.aff, np.eye(2), np.ones(2), f.filter_qp.F, np.zeros(2), N=f.N,
                  n_terminal=f.n_terminal, u_reg=f.u_reg)
    with pytest.raises(SafetyFilterError, match="prepare"):
        qp.solve(np.ones(qp.F.shape[0]))
    with pytest.raises(SafetyFilterError, match="solver"):
        SafetyFilter(gym.make(ENVS[0][0], **NOISE_FREE), data=f.data, solver="cvxpy")
