"""The archive checks that saved policies and shields share (``control.archive``)."""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from safe_deepc_gym.control.archive import PersistenceError, check_env, jsonable, require_meta
from safe_deepc_gym.planning import plan as plan_module


def test_require_meta_names_the_file_every_missing_entry_and_the_fix() -> None:
    meta = {"format": "safe_deepc_gym.DeePCTracker", "config": {}, "data": {}}
    require_meta(Path("p.npz"), meta, ("config", "data"))  # all there: no error
    with pytest.raises(PersistenceError) as e:
        require_meta(Path("p.npz"), meta, ("config", "n_sets", "data", "config_arrays"))
    msg = str(e.value)
    assert msg.startswith("p.npz: the metadata has no 'n_sets', 'config_arrays' entries")
    assert "(it has ['config', 'data', 'format'])" in msg
    assert msg.endswith("save the safe_deepc_gym.DeePCTracker again with save()")
    with pytest.raises(PersistenceError, match=r"no 'settings' entry \(it has \[\]\).*the object"):
        require_meta(Path("q.npz"), {}, ["settings"])


def test_jsonable_is_the_plans_and_the_archives() -> None:
    assert jsonable is plan_module.jsonable  # written once, in planning (below control)
    x = {1: (np.float64(0.5), np.arange(3)), "k": [np.int64(2), {"a": np.ones((1, 2))}]}
    out = jsonable(x)
    assert out == {"1": [0.5, [0, 1, 2]], "k": [2, {"a": [[1.0, 1.0]]}]}
    assert json.loads(json.dumps(out)) == out
    assert type(out["k"][0]) is int and type(out["1"][0]) is float


def _env(env_id: str | None) -> SimpleNamespace:
    base = SimpleNamespace(spec=None if env_id is None else SimpleNamespace(id=env_id),
                           scene=None)
    return SimpleNamespace(spec=base.spec, unwrapped=base)


def test_check_env_names_the_first_mismatch_and_the_fix() -> None:
    p, meta = Path("s.npz"), {"env_id": "SafeDeePC-Mecanum-v0", "scene": None}
    A, b = np.vstack([np.eye(2), -np.eye(2)]), np.ones(4)  # noqa: N806
    fit = {"what": "shield", "verb": "build", "how": "SafetyFilter(env)",
           "input_sets": ((A, b), (A.copy(), b.copy())), "outputs": ([0, 1], [0, 1])}
    check_env(p, meta, _env("SafeDeePC-Mecanum-v0"), **fit)  # the env it was saved for
    check_env(p, meta, _env(None), **fit)  # an unregistered env: the id is not checked
    with pytest.raises(PersistenceError, match=re.escape(
            "s.npz was saved for env 'SafeDeePC-Mecanum-v0', got 'SafeDeePC-Quadcopter-v0': "
            "load it with gym.make('SafeDeePC-Mecanum-v0') or build a new shield with "
            "SafetyFilter(env)")):
        check_env(p, meta, _env("SafeDeePC-Quadcopter-v0"), **fit)
    wide = {**fit, "input_sets": ((A, 2 * b), (A, b))}
    with pytest.raises(PersistenceError, match=re.escape(
            "s.npz: the env's input set U (4 facets, b = [2.0, 2.0, 2.0, 2.0]) is not the "
            "stored one (4 facets, b = [1.0, 1.0, 1.0, 1.0]); use the env the shield was "
            "saved for")):
        check_env(p, meta, _env(None), **wide)
    fewer = {**fit, "input_sets": ((A[:3], b[:3]), (A, b))}
    with pytest.raises(PersistenceError, match=r"\(3 facets, .*\(4 facets"):
        check_env(p, meta, _env(None), **fewer)
    with pytest.raises(PersistenceError, match=re.escape(
            "s.npz: the env's position outputs [1, 0] are not the stored [0, 1]; use the env "
            "the policy was saved for")):
        check_env(p, meta, _env(None), **{**fit, "what": "policy", "outputs": ([1, 0], [0, 1])})
