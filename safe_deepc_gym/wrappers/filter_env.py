"""What the safety filter takes from its env: sets, outputs, noise level, defaults and data.

A SafeDeePC-like env exposes ``env.unwrapped.scene`` (obstacles, workspace, ``d_min``),
``.input_set`` (the polytope ``U``), ``.output_indices`` (the position components of the output)
and the measured output ``info["output"]`` from ``reset`` and ``step`` (:func:`read_env`,
:func:`read_output`). Actions outside ``U`` are scaled radially towards the stop input onto
``U``, as the envs do (:func:`into_input_set`); the stop input must lie in the interior of ``U``.

The env's noise level ``sigma`` (``measurement_noise_std + process_noise_std`` of
``env.unwrapped``, 0 if absent) sets the filter's defaults:

* margin ``= 1 mm + 5 sigma`` (:func:`default_margin`): 1 mm covers the solver tolerances,
  ``3 sigma`` the measurement error of ``y_t`` and ``2 sigma`` the prediction error of the
  least-squares predictor; 2.6 cm on ``SafeDeePC-Mecanum-v0`` (``sigma`` = 5 mm);
* data length ``T_data`` = 200 samples for exact data (the paper's mecanum length: any
  persistently exciting length gives an exact predictor) and 1000 for noisy data (the
  predictor's error falls roughly like ``1 / sqrt(T_data)``) (:func:`default_data_length`).

Data are uniform inputs in ``U`` applied through ``env.unwrapped`` (a short time limit must not
cut them into pieces). Collisions during collection split the data into short experiments; when
the behavioural model rejects them, more data (twice as much each time, from random free starts)
are appended and the model is built again (:func:`collect_and_fit`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.filter_qp import SafetyFilterError
from safe_deepc_gym.control.from_env import position_hold
from safe_deepc_gym.data.collect import collect_data
from safe_deepc_gym.data.hold import quad_hold_position
from safe_deepc_gym.data.iodata import DataError, IOData
from safe_deepc_gym.envs.protocol import planning_scene
from safe_deepc_gym.geometry import as_halfspaces

__all__ = [
    "T_DATA_EXACT",
    "T_DATA_NOISY",
    "collect_and_fit",
    "collection_settings",
    "equilibrium_input",
    "default_data_length",
    "default_margin",
    "env_noise_std",
    "interior_stop_input",
    "into_input_set",
    "is_zero",
    "read_env",
    "read_output",
]

#: Default number of data samples on a noise-free env and on a noisy one.
T_DATA_EXACT = 200
T_DATA_NOISY = 1000
#: Collection attempts before a :class:`DataError` of the model is passed on.
COLLECT_ATTEMPTS = 4

R = TypeVar("R")
OutputFn = Callable[[Any, dict[str, Any]], ArrayLike]


def equilibrium_input(base: Any, n_u: int) -> FloatArray:
    """The env's stop input: ``equilibrium_input``, else ``hover_thrust_n`` per input, else 0."""
    eq = getattr(base, "equilibrium_input", None)
    if eq is not None:
        return np.asarray(eq, dtype=np.float64).ravel()
    hover = getattr(base, "hover_thrust_n", None)
    if hover is not None:
        return np.full(n_u, float(hover))
    return np.zeros(n_u)


def collection_settings(base: Any, output_fn: OutputFn | None = None) -> dict[str, Any]:
    """Keyword arguments of :func:`~safe_deepc_gym.data.collect_data` for the filter's data.

    A quadcopter (``robot.params`` and ``hover_thrust_n``) is open-loop unstable: its data are
    collected under :func:`~safe_deepc_gym.data.hold.quad_hold_position` at the scene's start
    with a dither of 0.3 around it (the demo's thrust-mode collection); any other env gets
    uniform inputs in ``U``.
    """
    kw: dict[str, Any] = {"output_fn": output_fn}
    robot = getattr(base, "robot", None)
    if hasattr(robot, "params") and hasattr(base, "hover_thrust_n"):
        anchor = np.asarray(base.scene.start, dtype=np.float64)
        kw.update(pre_controller=quad_hold_position(base, anchor), dither=0.3,
                  reset_options={"start": anchor})
    return kw


def hold_settings(base: Any, output_fn: OutputFn | None = None) -> dict[str, Any] | None:
    """:func:`collection_settings` under a position hold at the roomiest free point.

    The filter's second choice for a velocity-input robot whose uniform excitation ends the
    episode too often (a :class:`~safe_deepc_gym.data.CollectionError`: e.g. the mecanum's
    real body in a tight scene). The hold is the policy's data collection
    (:func:`~safe_deepc_gym.data.hold.hold_position` at
    :func:`~safe_deepc_gym.scenes.roomiest_point` of the planning scene, which includes the
    footprint). ``None`` for a quadcopter (it is held already).
    """
    kw = collection_settings(base, output_fn)
    if "pre_controller" in kw:
        return None
    anchor, hold = position_hold(planning_scene(base), base.output_indices)
    kw.update(pre_controller=hold, reset_options={"start": anchor})
    return kw


def read_env(env: Any) -> tuple[Any, tuple[int, ...], FloatArray, FloatArray]:
    """``(env.unwrapped, output_indices, Fu, fu)`` of a SafeDeePC-like env (``U = {Fu u <= fu}``).

    Raises
    ------
    SafetyFilterError
        If ``env.unwrapped`` lacks ``scene``, ``input_set`` or ``output_indices``.
    """
    base: Any = env.unwrapped  # duck-typed: any env exposing a Scene
    for attr in ("scene", "input_set", "output_indices"):
        if not hasattr(base, attr):
            raise SafetyFilterError(
                f"env.unwrapped has no {attr!r}: the SafetyFilter needs a SafeDeePC-like env "
                "(scene, input_set, output_indices, info['output'])"
            )
    output_indices = tuple(int(i) for i in np.asarray(base.output_indices).ravel())
    Fu, fu = as_halfspaces(base.input_set, "env.unwrapped.input_set", error=SafetyFilterError,
                           allow_tuple=False)
    return base, output_indices, Fu, fu


def read_output(info: dict[str, Any], n_y: int, obs: Any = None,
                output_fn: OutputFn | None = None) -> FloatArray:
    """The measured output (``output_fn(obs, info)``, else ``info["output"]``), ``n_y`` floats.

    ``n_y < 0``: any size. Non-finite entries are returned as they are (the filter reports
    ``"invalid_output"``).
    """
    if output_fn is not None:
        y = np.asarray(output_fn(obs, info), dtype=np.float64).ravel()
    elif "output" not in info:
        raise SafetyFilterError(
            "info has no 'output': the SafetyFilter needs the measured output y_t in "
            "info['output'] from reset and step, or SafetyFilter(env, output_fn=lambda obs, "
            "info: ...)"
        )
    else:
        y = np.asarray(info["output"], dtype=np.float64).ravel()
    if n_y >= 0 and y.shape != (n_y,):
        raise SafetyFilterError(f"info['output'] has shape {y.shape}, data have n_y={n_y}")
    return y


def interior_stop_input(stop_input: ArrayLike | None, Fu: FloatArray, fu: FloatArray,  # noqa: N803
                        ) -> tuple[FloatArray, FloatArray]:
    """The stop input (default zeros; :func:`equilibrium_input`) and its slacks in ``U``.

    The slacks ``fu - Fu u_stop`` must all be > 0.
    """
    n_u = Fu.shape[1]
    stop = np.zeros(n_u) if stop_input is None else np.asarray(stop_input,
                                                                dtype=np.float64).ravel()
    if stop.shape != (n_u,):
        raise SafetyFilterError(f"stop_input must have shape ({n_u},), got {stop.shape}")
    if np.any(Fu @ stop > fu + 1e-9):
        raise SafetyFilterError(f"stop_input {stop.tolist()} is not in U: pass an input in U")
    slack = fu - Fu @ stop
    if np.any(slack <= 0):
        raise SafetyFilterError(
            f"stop_input {stop.tolist()} must lie in the interior of U: pass the env's "
            "equilibrium input (stop_input=..., or env.unwrapped.equilibrium_input)")
    return stop, slack


def into_input_set(u: FloatArray, stop: FloatArray, Fu: FloatArray,  # noqa: N803
                   slack: FloatArray, *, zero_stop: bool = False) -> FloatArray:
    """``u`` scaled radially towards ``stop`` onto ``U`` if it lies outside (else ``u`` itself).

    ``slack`` is ``fu - Fu stop`` (:func:`interior_stop_input`). ``zero_stop``: every entry of
    ``stop`` is ``+0.0`` (:func:`is_zero`), so ``u - stop`` is ``u`` itself, bit for bit.
    """
    d = u if zero_stop else u - stop
    r = Fu.dot(d)
    r /= slack
    ratio = r.item(r.argmax())  # = float(np.max(r)) (argmax: no ufunc reduction)
    if ratio <= 1.0:
        return u
    return stop + d / ratio


def is_zero(v: FloatArray) -> bool:
    """Whether every entry of ``v`` is ``+0.0`` (``x - v`` is then ``x``, ``-0.0`` included)."""
    return all(x == 0.0 and math.copysign(1.0, x) > 0.0 for x in v.tolist())


def env_noise_std(base: Any) -> float:
    """Sum of the env's measurement and process noise standard deviations (0 if absent)."""
    return float(getattr(base, "measurement_noise_std", 0.0) or 0.0) + float(
        getattr(base, "process_noise_std", 0.0) or 0.0)


def default_margin(noise_std: float) -> float:
    """The filter's default safe-set margin (m): 1 mm, plus ``5 sigma`` of the env noise.

    1 mm covers the solver tolerances. On a noisy env, ``3 sigma`` bounds the measurement error
    of ``y_t`` and another ``2 sigma`` the prediction error of the least-squares predictor from
    :func:`default_data_length` samples (docs/filter.md has the measurements behind the rule).
    """
    return 1e-3 + (5.0 * noise_std if noise_std > 0.0 else 0.0)


def default_data_length(noise_std: float, n_u: int = 0, n_y: int = 0, depth: int = 0) -> int:
    """The filter's default ``T_data``: 200 samples for exact data, 1000 for noisy data.

    Exact (noise-free) LTI data give an exact predictor from any persistently exciting length;
    with noisy outputs the least-squares predictor's error falls roughly like ``1 / sqrt(T)``,
    and 1000 samples bring the one-step prediction error well below the margin. With the
    dimensions ``n_u``, ``n_y`` and the depth ``T_ini + N`` it is at least 1.2 times the length
    persistency of excitation needs for an order ``n_x <= n_y + 1``,
    ``(n_u + 1)(T_ini + N + 1 + n_y + 1) - 1`` (257 on the quadcopter with T_ini = 20, N = 10).
    """
    base = T_DATA_NOISY if noise_std > 0.0 else T_DATA_EXACT
    need = (n_u + 1) * (depth + 1 + n_y + 1) - 1 if n_u and depth else 0
    return max(base, math.ceil(1.2 * need))


def collect_and_fit(base: Any, T_data: int, seed: int,  # noqa: N803
                    fit: Callable[[IOData], R], **collect_kw: Any) -> tuple[IOData, R]:
    """Collect ``T_data`` uniform samples through ``base`` and ``fit`` a model to them.

    Parameters
    ----------
    base : gymnasium.Env
        The unwrapped env (:func:`safe_deepc_gym.data.collect_data`).
    T_data : int
        Samples of the first collection.
    seed : int
        Seed of the first collection; the ``a``-th extra collection (``T_data 2^a`` samples)
        uses ``seed + a``.
    fit : callable
        ``fit(data)``; a :class:`~safe_deepc_gym.data.iodata.DataError` asks for more data.
    **collect_kw
        More arguments of ``collect_data`` (:func:`collection_settings`); with
        ``reset_options`` the extra collections start there too (else at random free starts).

    Returns
    -------
    data, result
        The data ``fit`` accepted and its result.
    """
    more_opts = collect_kw.get("reset_options") or {"random_start": True}
    data = collect_data(base, T_data, signal="uniform", seed=seed, **collect_kw)
    attempt = 0
    while True:
        try:
            return data, fit(data)
        except DataError:
            attempt += 1
            if attempt == COLLECT_ATTEMPTS:
                raise
            kw = {**collect_kw, "reset_options": more_opts}
            more = collect_data(base, T_data * 2 ** attempt, signal="uniform",
                                seed=seed + attempt, **kw)
            data = IOData.concatenate([data, more])
