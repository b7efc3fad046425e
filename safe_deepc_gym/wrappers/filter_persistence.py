"""Save and load a configured :class:`~safe_deepc_gym.wrappers.SafetyFilter` (npz + JSON).

``shield.save("shield.npz")`` writes what the shield needs to filter again without collecting
data or estimating the noise (:mod:`~safe_deepc_gym.control.archive` format,
``format = "safe_deepc_gym.SafetyFilter"``):

* the recorded data (``data.u``, ``data.y``, ``data.starts``; ``dt`` and metadata in the JSON);
* the settings: ``T_ini``, ``N``, ``T_data``, ``n_terminal``, ``margin``, ``safe_set``,
  ``model_order``, ``robust``, ``lambda_sigma``, ``u_reg``, the solver and its options, ... (JSON
  ``settings``), the stop input (``stop_input``) and the data-driven choices ``autoconf`` and
  ``noise_estimate`` (JSON);
* the env id, the scene (name, SHA-256; the shield grows its safe sets from the scene online, so
  the scene and the margin are its plan) and the input set ``U`` (``input_set.A``,
  ``input_set.b``).

``SafetyFilter.load(path, env)`` wraps ``env`` in a shield with the stored data, model and
choices (the model is rebuilt from the data exactly as the saved shield built it, so the
filtered actions are bitwise the same for the same proposals and outputs). The env's id, scene,
``U`` and position outputs must be the stored ones (a mismatch raises, naming it and the fix).
Episode state and counters are not saved. ``output_fn`` is a function and is not stored (no
pickle): pass it to ``load``.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import MethodType
from typing import Any

import numpy as np

from safe_deepc_gym.control.archive import (
    PersistenceError,
    check_env,
    data_arrays,
    data_from_arrays,
    env_id_of,
    read_archive,
    require,
    require_meta,
    scene_record,
    write_archive,
)
from safe_deepc_gym.control.filter_qp import SafetyFilterError
from safe_deepc_gym.data.iodata import IOData

__all__ = ["KIND", "FilterPersistence", "load_filter", "save_filter"]

KIND = "safe_deepc_gym.SafetyFilter"
#: (constructor keyword, attribute of the filter) of the stored settings.
_SETTINGS = (("T_ini", "T_ini"), ("N", "N"), ("T_data", "T_data"),
             ("n_terminal", "n_terminal"), ("margin", "margin"), ("safe_set", "safe_set_kind"),
             ("model_order", "model_order"), ("robust", "robust"),
             ("lambda_sigma", "lambda_sigma"), ("u_reg", "u_reg"),
             ("correction_penalty", "correction_penalty"), ("enabled", "filter_enabled"),
             ("data_seed", "data_seed"), ("pass_tol", "pass_tol"), ("primal_tol", "primal_tol"),
             ("solver", "solver"), ("solver_options", "solver_options"),
             ("check_data", "check_data"), ("soft_margin", "soft_margin"))


def save_filter(shield: Any, path: str | os.PathLike[str]) -> Path:
    """Write ``shield`` to ``path`` (``.npz`` appended if missing); see the module docstring.

    Raises
    ------
    PersistenceError
        If a setting cannot be stored without pickle (``solver_options`` that are not JSON).
    """
    settings = {kw: getattr(shield, attr) for kw, attr in _SETTINGS}
    arrays, data_meta = data_arrays(shield.data)
    arrays["stop_input"] = np.asarray(shield.stop_input, dtype=np.float64)
    arrays["input_set.A"], arrays["input_set.b"] = shield._Fu, shield._fu
    meta = {
        "env_id": env_id_of(shield.env), "scene": scene_record(shield.scene),
        "data": data_meta, "settings": settings, "autoconf": dict(shield.autoconf),
        "noise_estimate": float(shield.noise_estimate),
        "output_indices": [int(i) for i in shield.output_indices],
        "output_fn": shield.output_fn is not None,
    }
    return write_archive(path, KIND, meta, arrays)


def load_filter(path: str | os.PathLike[str], env: Any, *, filter_cls: Any,
                output_fn: Any = None) -> Any:
    """Wrap ``env`` in the shield saved at ``path`` (no data collection, no noise estimate).

    Parameters
    ----------
    path : str or path-like
    env : gymnasium.Env
        An env with the stored id, scene, ``U`` and position outputs.
    filter_cls : type
        :class:`~safe_deepc_gym.wrappers.SafetyFilter` (or a subclass).
    output_fn : callable, optional
        The function the saved shield read its outputs with (functions are not stored).

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    PersistenceError
        A file refused by the archive checks (``read_archive``, ``require_meta``, ``require``
        of :mod:`~safe_deepc_gym.control.archive`), unknown stored settings, a missing
        ``output_fn``, or an env whose id, scene, ``U`` or outputs differ (named, with the fix).
    """
    p, meta, arrays = read_archive(path, KIND)
    require_meta(p, meta, ("settings", "data", "autoconf", "noise_estimate", "output_indices"))
    data = data_from_arrays(p, arrays, meta["data"])
    Fu = require(p, arrays, "input_set.A", (None, data.n_u))  # noqa: N806
    fu = require(p, arrays, "input_set.b", (Fu.shape[0],))
    stop = require(p, arrays, "stop_input", (data.n_u,))
    if meta.get("output_fn") and output_fn is None:
        raise PersistenceError(
            f"{p}: the saved shield read its outputs with an output_fn function, which is not "
            "stored (no pickle); pass it again: SafetyFilter.load(path, env, output_fn=...)")
    _check_env(p, meta, env, Fu, fu)
    settings = dict(meta["settings"])
    unknown = sorted(set(settings) - {kw for kw, _ in _SETTINGS})
    if unknown:
        raise PersistenceError(f"{p}: unknown stored settings {unknown}")
    shield = filter_cls.__new__(filter_cls)
    # the data-driven choices are the stored ones: the constructor's data step is replaced
    shield._fit_data = MethodType(_restore(data, meta), shield)
    try:
        filter_cls.__init__(shield, env, data=data, stop_input=stop, output_fn=output_fn,
                            **settings)
    except (SafetyFilterError, TypeError) as e:
        raise PersistenceError(f"{p}: the stored shield is invalid ({e})") from e
    finally:
        shield.__dict__.pop("_fit_data", None)
    return shield


def _restore(data: IOData, meta: dict[str, Any]) -> Any:
    """The constructor's data step for stored data: fit the model, take the stored choices."""

    def fit_data(self: Any, base: Any, data_arg: Any, margin: float | None,
                 n_terminal_auto: bool) -> None:
        self._fit(data)  # the model, as the saved shield fitted it to these data
        self.noise_estimate = float(meta["noise_estimate"])
        self.margin = float(meta["settings"]["margin"])
        self.T_data = int(meta["settings"]["T_data"])
        self.autoconf = dict(meta["autoconf"])

    return fit_data


def _check_env(p: Path, meta: dict[str, Any], env: Any, Fu: np.ndarray,  # noqa: N803
               fu: np.ndarray) -> None:
    """Env id, scene, ``U`` and position outputs of ``env`` against the stored ones."""
    base = env.unwrapped
    U = getattr(base, "input_set", None)  # noqa: N806
    sets = None if U is None else ((np.asarray(U.A, dtype=np.float64),
                                    np.asarray(U.b, dtype=np.float64)), (Fu, fu))
    oi = [int(i) for i in np.asarray(getattr(base, "output_indices", [])).ravel()]
    check_env(p, meta, env, what="shield", verb="build", how="SafetyFilter(env)",
              input_sets=sets, outputs=(oi, list(meta["output_indices"])))


class FilterPersistence:
    """``save`` / ``load`` of :class:`~safe_deepc_gym.wrappers.SafetyFilter` (a mixin)."""

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the configured shield to ``path`` (npz + JSON, :func:`save_filter`)."""
        return save_filter(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike[str], env: Any, *, output_fn: Any = None) -> Any:
        """Wrap ``env`` in the shield saved by :meth:`save` (:func:`load_filter`)."""
        return load_filter(path, env, filter_cls=cls, output_fn=output_fn)
