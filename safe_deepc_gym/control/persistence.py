"""Save and load a configured :class:`~safe_deepc_gym.control.DeePCTracker` (npz + JSON).

``policy.save("policy.npz")`` writes everything the policy needs to act again without
collecting data or planning (:mod:`~safe_deepc_gym.control.archive` format,
``format = "safe_deepc_gym.DeePCTracker"``):

* the recorded data: arrays ``data.u``, ``data.y``, ``data.starts`` (``dt`` and the data's
  metadata in the JSON);
* the settings: every field of :class:`~safe_deepc_gym.control.TrackerConfig` (numbers and
  strings in the JSON ``config``; the input set ``U`` as ``config.input_set.A`` /
  ``config.input_set.b``; ``Q``, ``R``, ``stop_input``, ``u_ref``, ``Q_other``, ``y_other_ref``
  as ``config.<name>``) and the data-driven choices ``autoconf`` (JSON);
* the plan: the safe sets as halfspaces ``plan.set<i>.A``, ``plan.set<i>.b`` (as the tracker
  read them, the last the target), the references ``plan.references`` (one per set, the last
  the target's centre) and, when the policy came from ``from_env``, the
  :class:`~safe_deepc_gym.planning.SafeSetPlan` (JSON ``safe_set_plan``) for ``policy.plan``;
* the env id and the scene (name, SHA-256).

``DeePCTracker.load(path, env=None)`` rebuilds the tracker from these (the same model, QP and
sets: its actions are bitwise those of the saved policy for the same outputs). With ``env`` the
env id, the scene, ``U`` and the position outputs are checked against the stored ones. The
episode state (history, statistics, diagnostics) is not saved: a loaded policy starts a new
episode. ``obs_to_output`` is a function and is not stored (no pickle): pass it to ``load``.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.archive import (
    PersistenceError,
    check_env,
    data_arrays,
    data_from_arrays,
    env_id_of,
    jsonable,
    read_archive,
    require,
    require_meta,
    scene_record,
    write_archive,
)
from safe_deepc_gym.control.config import TrackerConfig, TrackerConfigError
from safe_deepc_gym.geometry import Polytope, as_halfspaces
from safe_deepc_gym.planning import SafeSetPlan

__all__ = ["KIND", "PersistenceError", "TrackerPersistence", "load_tracker", "save_tracker"]

KIND = "safe_deepc_gym.DeePCTracker"
#: Config fields stored as arrays (``config.<name>``), and the input set (two arrays).
_ARRAY_FIELDS = ("stop_input", "Q", "R", "u_ref", "Q_other", "y_other_ref")
_SKIP = ("input_set", "obs_to_output", *_ARRAY_FIELDS)


@dataclasses.dataclass(frozen=True)
class _StoredSet:
    """A stored safe set ``{p : A p <= b}`` (``center``: the target's reference)."""

    A: FloatArray
    b: FloatArray
    center: FloatArray | None = None


@dataclasses.dataclass(frozen=True)
class _StoredPlan:
    """The sets and references as the tracker read them (``plan.sets``, ``plan.references``)."""

    sets: list[_StoredSet]
    references: FloatArray


def save_tracker(tracker: Any, path: str | os.PathLike[str], env: Any = None) -> Path:
    """Write ``tracker`` to ``path`` (``.npz`` appended if missing); see the module docstring.

    Parameters
    ----------
    tracker : DeePCTracker
    path : str or path-like
    env : gymnasium.Env, optional
        Records its id (and its scene when the tracker has no ``plan``) for the load checks.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    PersistenceError
        If a setting cannot be stored without pickle (``solver_options`` that are not JSON).
    """
    c: TrackerConfig = tracker.config
    config: dict[str, Any] = {f.name: getattr(c, f.name) for f in dataclasses.fields(c)
                              if f.name not in _SKIP}
    config["output_indices"] = list(tracker.output_indices)
    if c.other_outputs is not None:
        config["other_outputs"] = [int(i) for i in c.other_outputs]
    arrays, data_meta = data_arrays(tracker.data)
    present = []
    for name in _ARRAY_FIELDS:
        value = getattr(c, name)
        if value is not None:
            arrays[f"config.{name}"] = np.asarray(value, dtype=np.float64)
            present.append(name)
    if c.input_set is not None:
        Fu, fu = as_halfspaces(c.input_set, "input_set", PersistenceError)
        arrays["config.input_set.A"], arrays["config.input_set.b"] = Fu, fu
    setup = tracker.setup
    for i, (A, b) in enumerate(setup.sets):
        arrays[f"plan.set{i}.A"], arrays[f"plan.set{i}.b"] = A, b
    arrays["plan.references"] = setup.references
    plan = getattr(tracker, "plan", None)
    if env is not None:
        scene = scene_record(getattr(env.unwrapped, "scene", None))
    else:  # the plan's scene: its d_min includes the planning margin
        scene = scene_record(getattr(plan, "scene", None), planning=True)
    meta = {
        "env_id": env_id_of(env), "scene": scene, "data": data_meta,
        "config": config, "config_arrays": present, "input_set": c.input_set is not None,
        "input_set_polytope": isinstance(c.input_set, Polytope),
        "obs_to_output": c.obs_to_output is not None, "n_sets": len(setup.sets),
        "autoconf": jsonable(getattr(tracker, "autoconf", None)),
        "safe_set_plan": plan.to_dict() if isinstance(plan, SafeSetPlan) else None,
    }
    return write_archive(path, KIND, meta, arrays)


def load_tracker(path: str | os.PathLike[str], env: Any = None, *, tracker_cls: type,
                 obs_to_output: Any = None) -> Any:
    """Read a tracker written by :func:`save_tracker` (no data collection, no planning).

    Parameters
    ----------
    path : str or path-like
    env : gymnasium.Env, optional
        Checked against the stored env id, scene, input set and position outputs.
    tracker_cls : type
        :class:`~safe_deepc_gym.control.DeePCTracker` (passed in: this module sits below it).
    obs_to_output : callable, optional
        The function the saved tracker had (functions are not stored).

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    PersistenceError
        A file that :func:`~safe_deepc_gym.control.archive.read_archive` or
        :func:`~safe_deepc_gym.control.archive.require_meta` refuses, a stored setting or
        array the tracker does not take, a missing ``obs_to_output``, or an env that does not
        fit (the message names the mismatch and the fix).
    """
    p, meta, arrays = read_archive(path, KIND)
    require_meta(p, meta, ("config", "data", "n_sets", "config_arrays"))
    data = data_from_arrays(p, arrays, meta["data"])
    kwargs = dict(meta["config"])
    for name in meta["config_arrays"]:
        if name not in _ARRAY_FIELDS:
            raise PersistenceError(f"{p}: unknown stored setting {name!r}")
        kwargs[name] = require(p, arrays, f"config.{name}", None)
    if meta.get("input_set"):
        Fu = require(p, arrays, "config.input_set.A", (None, data.n_u))  # noqa: N806
        fu = require(p, arrays, "config.input_set.b", (Fu.shape[0],))
        kwargs["input_set"] = Polytope._trusted(Fu, fu) if meta.get("input_set_polytope") \
            else (Fu, fu)
    if meta.get("obs_to_output") and obs_to_output is None:
        raise PersistenceError(
            f"{p}: the saved policy read its outputs with an obs_to_output function, which is "
            "not stored (no pickle); pass it again: DeePCTracker.load(path, "
            "obs_to_output=...)")
    kwargs["obs_to_output"] = obs_to_output
    plan = _stored_plan(p, arrays, int(meta["n_sets"]))
    if env is not None:
        _check_env(p, meta, env, kwargs)
    try:
        config = TrackerConfig(**kwargs)
        tracker = tracker_cls(data, plan, config)
    except (TrackerConfigError, TypeError) as e:
        raise PersistenceError(f"{p}: the stored policy is invalid ({e})") from e
    if meta.get("autoconf") is not None:
        setattr(tracker, "autoconf", meta["autoconf"])  # noqa: B010 - as from_env sets it
    if meta.get("safe_set_plan") is not None:
        setattr(tracker, "plan", SafeSetPlan.from_dict(meta["safe_set_plan"]))  # noqa: B010
    return tracker


def _stored_plan(p: Path, arrays: dict[str, np.ndarray], n_sets: int) -> _StoredPlan:
    refs = require(p, arrays, "plan.references", (n_sets, None))
    n_pos = refs.shape[1]
    sets = []
    for i in range(n_sets):
        A = require(p, arrays, f"plan.set{i}.A", (None, n_pos))  # noqa: N806
        b = require(p, arrays, f"plan.set{i}.b", (A.shape[0],))
        sets.append(_StoredSet(A, b, refs[i] if i == n_sets - 1 else None))
    return _StoredPlan(sets, refs[:-1])


def _check_env(p: Path, meta: dict[str, Any], env: Any, kwargs: dict[str, Any]) -> None:
    """Env id, scene, ``U`` and position outputs of ``env`` against the stored ones."""
    base = env.unwrapped
    U = getattr(env, "input_set", None) or getattr(base, "input_set", None)  # noqa: N806
    sets = None
    if U is not None and "input_set" in kwargs:
        sets = (as_halfspaces(U, "env input_set", PersistenceError),
                as_halfspaces(kwargs["input_set"], "stored input_set", PersistenceError))
    oi, stored = getattr(base, "output_indices", None), kwargs.get("output_indices")
    check_env(p, meta, env, what="policy", verb="configure", how="DeePCTracker.from_env(env)",
              input_sets=sets,
              outputs=None if oi is None or stored is None else ([int(i) for i in oi], stored))


class TrackerPersistence:
    """``save`` / ``load`` of :class:`~safe_deepc_gym.control.DeePCTracker` (a mixin)."""

    def save(self, path: str | os.PathLike[str], env: Any = None) -> Path:
        """Write the configured policy to ``path`` (npz + JSON, :func:`save_tracker`)."""
        return save_tracker(self, path, env)

    @classmethod
    def load(cls, path: str | os.PathLike[str], env: Any = None, *,
             obs_to_output: Any = None) -> Any:
        """A policy saved by :meth:`save`, checked against ``env`` (:func:`load_tracker`)."""
        return load_tracker(path, env, tracker_cls=cls, obs_to_output=obs_to_output)
