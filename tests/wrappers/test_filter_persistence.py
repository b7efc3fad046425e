"""A saved shield filters as the one it was saved from; bad files and envs raise clear errors."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import safe_deepc_gym  # noqa: F401  (registers the ids)
from safe_deepc_gym.control.archive import PersistenceError
from safe_deepc_gym.wrappers import SafetyFilter

ENV_ID = "SafeDeePC-Workspace2D-v0"


def _episode(shield: SafetyFilter, seed: int, steps: int = 150) -> tuple[np.ndarray, int]:
    """Applied actions of a seeded random agent (twice the action bounds: it hits things)."""
    rng = np.random.default_rng(seed)
    space = shield.action_space
    shield.reset(seed=seed)
    applied, interventions = [], 0
    for _ in range(steps):
        _, _, terminated, truncated, info = shield.step(
            2.0 * rng.uniform(space.low, space.high))
        applied.append(info["safety_filter"]["applied"])
        interventions += int(info["safety_filter"]["intervened"])
        if terminated or truncated:
            break
    return np.array(applied), interventions


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> tuple[SafetyFilter, Path]:
    shield = SafetyFilter(gym.make(ENV_ID))
    return shield, shield.save(tmp_path_factory.mktemp("shield") / "shield")


def test_loaded_shield_filters_bitwise_as_the_saved_one(saved: tuple[SafetyFilter, Path]
                                                        ) -> None:
    shield, path = saved
    loaded = SafetyFilter.load(path, gym.make(ENV_ID))
    assert loaded.autoconf == shield.autoconf and loaded.margin == shield.margin
    assert loaded.noise_estimate == shield.noise_estimate and loaded.T_data == shield.T_data
    np.testing.assert_array_equal(loaded.data.y, shield.data.y)
    for seed in (1, 2):
        a, n_a = _episode(shield, seed)
        b, n_b = _episode(loaded, seed)
        assert n_a > 0 and n_a == n_b  # the shield had to act
        np.testing.assert_array_equal(a, b)


def test_env_mismatches_are_named(saved: tuple[SafetyFilter, Path]) -> None:
    _, path = saved
    with pytest.raises(PersistenceError, match="saved for env 'SafeDeePC-Workspace2D-v0'"):
        SafetyFilter.load(path, gym.make("SafeDeePC-Mecanum-v0"))
    with pytest.raises(PersistenceError, match="six_obstacles.*two_obstacles.*obstacles"):
        SafetyFilter.load(path, gym.make(ENV_ID, scene="two_obstacles"))


def test_bad_files_raise(saved: tuple[SafetyFilter, Path], tmp_path: Path) -> None:
    shield, path = saved
    cut = tmp_path / "cut.npz"
    cut.write_bytes(path.read_bytes()[:500])
    with pytest.raises(PersistenceError, match="corrupted"):
        SafetyFilter.load(cut, gym.make(ENV_ID))
    with np.load(path, allow_pickle=False) as z:
        arrays: dict[str, Any] = {k: z[k] for k in z.files}
    arrays["stop_input"] = np.zeros(3)
    np.savez(tmp_path / "wrong.npz", **arrays)
    with pytest.raises(PersistenceError, match="'stop_input' has shape \\(3,\\)"):
        SafetyFilter.load(tmp_path / "wrong.npz", gym.make(ENV_ID))
    from safe_deepc_gym.control import DeePCTracker
    with pytest.raises(PersistenceError, match="holds 'safe_deepc_gym.SafetyFilter'"):
        DeePCTracker.load(path)
    meta = json.loads(str(arrays["metadata_json"]))
    del meta["noise_estimate"], meta["autoconf"]
    np.savez(tmp_path / "short.npz", **{**arrays, "metadata_json": np.array(json.dumps(meta))})
    want = re.escape(f"{tmp_path / 'short.npz'}: the metadata has no 'autoconf', "
                     "'noise_estimate' entries")
    with pytest.raises(PersistenceError, match=want + ".*save the safe_deepc_gym.SafetyFilter"):
        SafetyFilter.load(tmp_path / "short.npz", gym.make(ENV_ID))


def test_output_fn_is_asked_for(tmp_path: Path) -> None:
    def fn(obs: Any, info: dict[str, Any]) -> Any:
        return info["output"]

    shield = SafetyFilter(gym.make(ENV_ID), output_fn=fn)
    path = shield.save(tmp_path / "s.npz")
    with pytest.raises(PersistenceError, match="output_fn.*pass it again"):
        SafetyFilter.load(path, gym.make(ENV_ID))
    assert SafetyFilter.load(path, gym.make(ENV_ID), output_fn=fn).output_fn is fn
