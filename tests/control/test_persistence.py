"""A saved policy acts as the one it was saved from; bad files and envs raise clear errors."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401  (registers the ids)
from safe_deepc_gym.control import DeePCTracker
from safe_deepc_gym.control.archive import FORMAT_VERSION, PersistenceError
from safe_deepc_gym.data.storage import save_data
from safe_deepc_gym.planning import SafeSetPlan

IDS = ("SafeDeePC-Mecanum-v0", "SafeDeePC-Workspace2D-v0")


def _episode(env: gym.Env[Any, Any], policy: DeePCTracker, seed: int,
             steps: int = 120) -> np.ndarray:
    policy.reset()
    obs, info = env.reset(seed=seed)
    actions = []
    for _ in range(steps):
        action, _ = policy.predict(obs, output=info["output"])
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        policy.observe(info["applied_action"], info["output"])
        if terminated or truncated or info["is_success"]:
            break
    return np.array(actions)


@pytest.fixture(scope="module", params=IDS)
def saved(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
          ) -> tuple[str, DeePCTracker, Path]:
    env = gym.make(request.param)
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False)
    path = policy.save(tmp_path_factory.mktemp("policy") / "policy", env=env)
    return request.param, policy, path


def _rewrite(src: Path, dst: Path, **changes: Any) -> Path:
    """A copy of the archive ``src`` with arrays replaced (``None``: removed)."""
    with np.load(src, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    for k, v in changes.items():
        key = k.replace("__", ".")
        if v is None:
            arrays.pop(key)
        else:
            arrays[key] = v
    np.savez(dst, **arrays)
    return dst


def test_loaded_policy_acts_bitwise_as_the_saved_one(saved: tuple[str, DeePCTracker, Path]
                                                     ) -> None:
    env_id, policy, path = saved
    env = gym.make(env_id)
    loaded = DeePCTracker.load(path, env)
    assert path.suffix == ".npz"
    with np.load(path, allow_pickle=False) as z:  # no object arrays: readable without pickle
        assert "metadata_json" in z.files and "data.u" in z.files
    a = _episode(env, policy, seed=3)
    b = _episode(env, loaded, seed=3)
    assert a.shape == b.shape and len(a) > 10
    np.testing.assert_array_equal(a, b)
    assert loaded.config.T_ini == policy.config.T_ini and loaded.config.N == policy.config.N
    assert loaded.rank == policy.rank and loaded.solver == policy.solver
    np.testing.assert_array_equal(loaded.data.u, policy.data.u)
    assert loaded.autoconf == policy.autoconf
    assert isinstance(loaded.plan, SafeSetPlan) and loaded.plan.n_sets == policy.plan.n_sets
    assert loaded.plan.verify().ok


def test_load_without_env_and_the_env_checks(saved: tuple[str, DeePCTracker, Path],
                                             tmp_path: Path) -> None:
    env_id, policy, path = saved
    assert DeePCTracker.load(path).n_sets == policy.n_sets
    other = "SafeDeePC-Workspace2D-v0" if env_id != IDS[1] else IDS[0]
    with pytest.raises(PersistenceError, match=f"saved for env '{env_id}'.*gym.make"):
        DeePCTracker.load(path, gym.make(other))
    scene = "two_obstacles" if env_id == IDS[1] else "six_obstacles"
    with pytest.raises(PersistenceError, match="saved for scene .*differs.*from_env"):
        DeePCTracker.load(path, gym.make(env_id, scene=scene))


def test_a_policy_saved_without_env_checks_the_plan_scene(tmp_path: Path) -> None:
    env = gym.make(IDS[1])
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False, T=120)
    path = policy.save(tmp_path / "p.npz")
    assert DeePCTracker.load(path, env).n_sets == policy.n_sets  # plan d_min >= the env's
    with pytest.raises(PersistenceError, match="obstacles"):
        DeePCTracker.load(path, gym.make(IDS[1], scene="two_obstacles"))


def test_corrupted_and_foreign_files_raise(saved: tuple[str, DeePCTracker, Path],
                                          tmp_path: Path) -> None:
    _, policy, path = saved
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[:2000])
    with pytest.raises(PersistenceError, match="corrupted"):
        DeePCTracker.load(bad)
    with pytest.raises(FileNotFoundError, match="no saved"):
        DeePCTracker.load(tmp_path / "missing.npz")
    data_file = save_data(tmp_path / "data.npz", policy.data)
    with pytest.raises(PersistenceError, match="not 'safe_deepc_gym.DeePCTracker'"):
        DeePCTracker.load(data_file)
    short = _rewrite(path, tmp_path / "short.npz", plan__set0__A=np.zeros((3, 7)))
    with pytest.raises(PersistenceError, match="'plan.set0.A' has shape \\(3, 7\\)"):
        DeePCTracker.load(short)
    gone = _rewrite(path, tmp_path / "gone.npz", data__y=None)
    with pytest.raises(PersistenceError, match="'data.y' is missing"):
        DeePCTracker.load(gone)
    with np.load(path, allow_pickle=False) as z:
        meta = str(z["metadata_json"]).replace(f'"format_version": {FORMAT_VERSION}',
                                               '"format_version": 99')
    future = _rewrite(path, tmp_path / "future.npz", metadata_json=np.array(meta))
    with pytest.raises(PersistenceError, match="format version 99 .*not supported"):
        DeePCTracker.load(future)
    meta = meta.replace('"format_version": 99', f'"format_version": {FORMAT_VERSION}')
    cut = _rewrite(path, tmp_path / "cut.npz", metadata_json=np.array(
        meta.replace('"n_sets":', '"n_sets_":').replace('"config":', '"config_":')))
    with pytest.raises(PersistenceError, match="cut.npz: the metadata has no 'config', 'n_sets' "
                       "entries .*save the safe_deepc_gym.DeePCTracker again"):
        DeePCTracker.load(cut)


def test_functions_are_not_stored_but_asked_for(tmp_path: Path) -> None:
    env = gym.make(IDS[1])
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False, T=120,
                                   obs_to_output=lambda obs: obs[:2])
    path = policy.save(tmp_path / "f")
    with pytest.raises(PersistenceError, match="obs_to_output.*pass it again"):
        DeePCTracker.load(path, env)
    loaded = DeePCTracker.load(path, env, obs_to_output=lambda obs: obs[:2])
    assert loaded.config.obs_to_output is not None


def test_unserialisable_settings_are_refused(tmp_path: Path) -> None:
    env = gym.make(IDS[1])
    policy = DeePCTracker.from_env(env, seed=0, autoconf=False, T=120)
    policy.config = policy.config.__class__(**{**policy.config.__dict__,
                                               "solver_options": {"x": object()}})
    with pytest.raises(PersistenceError, match="not JSON-serialisable"):
        policy.save(tmp_path / "x")


def test_pickling_or_copying_a_policy_is_refused_with_the_way_to_save_it(
        saved: tuple[str, DeePCTracker, Path]) -> None:
    _, policy, _ = saved
    for attempt in (pickle.dumps, copy.deepcopy):
        with pytest.raises(TypeError, match=r"policy\.save\(path.*DeePCTracker\.load"):
            attempt(policy)
