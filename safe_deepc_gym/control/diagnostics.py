"""Per-step record of the safe-set tracker and the reading of the measured output.

:class:`StepDiagnostics` is what :class:`~safe_deepc_gym.control.DeePCTracker` keeps for every
step (active set, switch, fallback, betas of the contraction (11)/(12), timings, residuals,
predicted sequences). :func:`read_output` takes the output ``y_t`` from the arguments of an
SB3-like ``predict`` call (:func:`unbatch` first removes the batch axis of a one-env
``VecEnv`` observation, as ``stable_baselines3.common.evaluation.evaluate_policy`` passes it).

Statuses of :attr:`StepDiagnostics.status` besides the solver's own (``"solved"``, ...):

``"invalid_output"``
    The measured output has a NaN or an infinite entry: the stop input is returned, the output
    is not pushed into the initial trajectory (the last valid one is repeated), counted in
    ``stats["invalid_output"]``.
``"solver_error"``
    The solver raised (the exception text is in :attr:`StepDiagnostics.error`): a counted
    fallback (``stats["solver_errors"]`` and ``fallback_shifted``/``fallback_stop``).
``"rejected"``
    The solver reported a solution that fails the independent check of
    :func:`~safe_deepc_gym.control.certify.certify_solution` (the failed test in
    :attr:`StepDiagnostics.certificate`): a counted fallback (``stats["rejected"]``).
``"internal_error"``
    Any other exception of the step (a bug): a counted fallback (``stats["internal_errors"]``).
``"stalled"``
    A certified step that completes a stall (:mod:`~safe_deepc_gym.control.stall`): its input
    is applied, the stall is counted (``stats["stalls"]``) and resolved where possible.
``"stopping_short"``, ``"waiting"``, ``"evading"``
    With a moving-obstacle forecast (:mod:`~safe_deepc_gym.control.moving`) the plan came
    within ``d_min`` of a forecast obstacle: the policy follows it part way and stops, waits
    (the stop input) or evades (``stats["short_stops"]``, ``"waits"``, ``"evasions"``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import F64, FloatArray
from safe_deepc_gym.control.config import TrackerConfigError

__all__ = ["StepDiagnostics", "all_finite", "ini_residual", "read_output", "unbatch"]


class LazyPrediction(Protocol):
    """What a :class:`StepDiagnostics` needs to form its predictions on demand."""

    def outputs(self, x: FloatArray, theta: FloatArray) -> FloatArray:
        """Predicted positions ``y_{1..N|t}`` of the solver's vector ``x``."""

    def betas(self, j: int, x: FloatArray, theta: FloatArray, p: FloatArray,
              yseq: FloatArray | None = None) -> FloatArray:
        """Tightest monotone contraction factors of ``x`` in set ``j``."""


_FIELDS = ("t", "active_set", "switched", "outside_set", "status", "fallback", "action",
           "betas", "solve_time", "setup_time", "total_time", "objective", "primal_residual",
           "iterations", "sigma_norm", "ini_residual", "predicted_inputs", "predicted_outputs",
           "certificate", "error", "stalled")
#: Arrays up to this size are summed as Python floats by :func:`all_finite`.
_SHORT = 16
#: The fields formed on first read (properties over private slots).
_LAZY = ("betas", "predicted_outputs", "ini_residual")


class StepDiagnostics:
    """Per-step record of :class:`~safe_deepc_gym.control.DeePCTracker`.

    The predicted outputs and the betas of a solved step, and OPT's ``ini_residual``, are
    formed when first read (the tracker's default, a cheap record) or at the step
    (``detailed_diagnostics=True``); the values are the same.

    Attributes
    ----------
    t, active_set : int
        Step and active set index (Algorithm 4).
    switched, outside_set : bool
        The active set changed; ``y_t`` lies outside the active set.
    status : str
        Solver status.
    fallback : {"shifted", "stop"} or None
        The fallback used (``None``: the QP's first input was applied).
    action : ndarray (n_u,)
    solve_time, setup_time, total_time : float
        Seconds (``setup_time`` includes the vector updates of the step).
    objective : float
        In the original units (the solver sees a scaled objective).
    primal_residual : float
    iterations : int
    sigma_norm : float
        ``||sigma||`` of ROPT (``detailed_diagnostics``), NaN otherwise.
    predicted_inputs : ndarray or None
        The solution's input sequence (``predicted_outputs``, ``betas`` and ``ini_residual``:
        the properties).
    certificate : str or None
        The failed test of the independent check (status ``"rejected"``), else ``None``.
    error : str or None
        The exception of a ``"solver_error"`` / ``"internal_error"`` step.
    stalled : bool
        The step completed a stall (status ``"stalled"``).
    """

    __slots__ = (*(f for f in _FIELDS if f not in _LAZY), "_betas", "_outputs", "_lazy",
                 "_ini_residual", "_ini_source")

    def __init__(self, t: int, active_set: int, switched: bool, outside_set: bool,
                 status: str, fallback: str | None, action: FloatArray,
                 betas: FloatArray | None, solve_time: float, setup_time: float,
                 total_time: float, objective: float, primal_residual: float, iterations: int,
                 sigma_norm: float = float("nan"), ini_residual: float = 0.0,
                 predicted_inputs: FloatArray | None = None,
                 predicted_outputs: FloatArray | None = None, certificate: str | None = None,
                 error: str | None = None, stalled: bool = False,
                 lazy: tuple[LazyPrediction, int, FloatArray, FloatArray, FloatArray] | None
                 = None, ini_source: tuple[FloatArray, FloatArray] | None = None) -> None:
        self.t, self.active_set, self.switched, self.outside_set = t, active_set, switched, \
            outside_set
        self.status, self.fallback, self.action = status, fallback, action
        self._betas, self._outputs = betas, predicted_outputs
        self.solve_time, self.setup_time, self.total_time = solve_time, setup_time, total_time
        self.objective, self.primal_residual, self.iterations = objective, primal_residual, \
            iterations
        self.sigma_norm, self._ini_residual = sigma_norm, ini_residual
        #: ``(ini_residual_map, theta)``: forms ``ini_residual`` when first read (OPT)
        self._ini_source = ini_source
        self.predicted_inputs = predicted_inputs
        self.certificate, self.error, self.stalled = certificate, error, stalled
        #: ``(source, j, x, theta, p)``: forms the outputs and betas when first read
        self._lazy = lazy

    @property
    def predicted_outputs(self) -> FloatArray | None:
        """The solution's predicted positions ``y_{1..N|t}`` (N, n_pos), or None."""
        if self._outputs is None and self._lazy is not None:
            src, _j, x, theta, _p = self._lazy
            self._outputs = src.outputs(x, theta)
        return self._outputs

    @predicted_outputs.setter
    def predicted_outputs(self, value: FloatArray | None) -> None:
        self._outputs = value

    @property
    def ini_residual(self) -> float:
        """OPT: largest residual of the initial-trajectory equations (:func:`ini_residual`)."""
        if self._ini_source is not None:
            self._ini_residual = ini_residual(*self._ini_source)
            self._ini_source = None
        return self._ini_residual

    @ini_residual.setter
    def ini_residual(self, value: float) -> None:
        self._ini_residual, self._ini_source = value, None

    @property
    def betas(self) -> FloatArray | None:
        """The tightest monotone contraction factors (N + 1), or None."""
        if self._betas is None and self._lazy is not None:
            src, j, x, theta, p = self._lazy
            self._betas = src.betas(j, x, theta, p, self.predicted_outputs)
        return self._betas

    @betas.setter
    def betas(self, value: FloatArray | None) -> None:
        self._betas = value

    def as_dict(self) -> dict[str, Any]:
        """Every attribute by name (the predictions formed)."""
        return {f: getattr(self, f) for f in _FIELDS}

    def __repr__(self) -> str:
        body = ", ".join(f"{f}={getattr(self, f)!r}" for f in _FIELDS)
        return f"StepDiagnostics({body})"


def ini_residual(residual_map: FloatArray, theta: FloatArray) -> float:
    """``max |ini_residual_map theta|`` (0 for an empty map): OPT's initial-trajectory residual."""
    return float(np.max(np.abs(residual_map @ theta), initial=0.0))


def all_finite(a: FloatArray) -> bool:
    """Whether every entry of the 1-D array ``a`` is finite.

    A finite sum first (NaN and inf make it non-finite): of the entries as Python floats for a
    short array (an output, an input: cheaper than a BLAS call), else of the squares (one BLAS
    dot, cheaper than a ufunc reduction); only if it is not (a NaN, an inf or an overflow) the
    exact test.
    """
    if a.size <= _SHORT and a.ndim == 1:
        return math.isfinite(sum(a.tolist())) or bool(np.all(np.isfinite(a)))
    return math.isfinite(a.dot(a)) or bool(np.all(np.isfinite(a)))


def unbatch(observation: Any) -> tuple[Any, bool]:
    """``(observation, batched)``: drop the batch axis of a one-env ``VecEnv`` observation.

    A 2-D array of one row (or a dict whose ``"output"`` is one) is a batch of one: its row is
    returned and ``batched`` is True (the caller then returns a batched action).

    Raises
    ------
    TrackerConfigError
        For a batch of more than one env (the tracker keeps one episode's history).
    """
    arr = observation.get("output") if isinstance(observation, dict) else observation
    if isinstance(arr, np.ndarray) and arr.ndim == 2:
        if arr.shape[0] != 1:
            raise TrackerConfigError(
                f"the tracker drives one env, got a batch of {arr.shape[0]} observations: use "
                "a VecEnv with one env (n_envs=1) or one tracker per env"
            )
        if isinstance(observation, dict):
            return {k: np.asarray(v)[0] for k, v in observation.items()}, True
        return arr[0], True
    return observation, False


def read_output(observation: Any, output: ArrayLike | None, info: dict[str, Any] | None,
                obs_to_output: Callable[[Any], ArrayLike] | None, n_y: int) -> FloatArray:
    """The measured output ``y_t`` (n_y,) of a ``predict`` call.

    Taken, in this order, from ``output``, ``info["output"]``, ``obs_to_output(observation)``,
    ``observation["output"]`` (dict observations) or the observation itself; a flat observation
    longer than ``n_y`` gives its first ``n_y`` entries (the layout of every ``SafeDeePC-*``
    env: ``[output, extra, target centre - position]``; an env with another layout passes
    ``obs_to_output``). NaN/inf entries are returned as they are (the caller flags them).

    Raises
    ------
    TrackerConfigError
        If the result does not have ``n_y`` entries.
    """
    if (type(output) is np.ndarray and output.dtype is F64 and output.shape == (n_y,)
            and output.strides == (8,)):
        return output  # the memory asarray(...).ravel() would view (an env's info["output"])
    if output is not None:
        y = np.asarray(output, dtype=np.float64).ravel()
    elif info is not None and "output" in info:
        y = np.asarray(info["output"], dtype=np.float64).ravel()
    elif obs_to_output is not None:
        y = np.asarray(obs_to_output(observation), dtype=np.float64).ravel()
    elif isinstance(observation, dict) and "output" in observation:
        y = np.asarray(observation["output"], dtype=np.float64).ravel()
    else:
        y = np.asarray(observation, dtype=np.float64).ravel()
        if np.ndim(observation) == 1 and y.shape[0] > n_y:
            y = y[:n_y]
    if y.shape != (n_y,):
        raise TrackerConfigError(
            f"the output must have {n_y} entries, got shape {y.shape}: pass "
            "predict(obs, output=info['output']) or obs_to_output=... to the tracker"
        )
    return y
