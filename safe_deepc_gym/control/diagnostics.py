"""Per-step record of the safe-set tracker and the reading of the measured output.

:class:`StepDiagnostics` is what :class:`~safe_deepc_gym.control.DeePCTracker` keeps for every
step (active set, switch, fallback, betas of the contraction (11)/(12), timings, residuals,
predicted sequences). :func:`read_output` takes the output ``y_t`` from the arguments of an
SB3-like ``predict`` call.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.config import TrackerConfigError

__all__ = ["StepDiagnostics", "read_output"]


@dataclass
class StepDiagnostics:
    """Per-step record of :class:`~safe_deepc_gym.control.DeePCTracker`.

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
    betas : ndarray (N + 1,) or None
        The tightest monotone contraction factors of the solution.
    solve_time, setup_time, total_time : float
        Seconds (``setup_time`` includes the vector updates of the step).
    objective : float
        In the original units (the solver sees a scaled objective).
    primal_residual : float
    iterations : int
    sigma_norm : float
        ``||sigma||`` of ROPT (``detailed_diagnostics``), NaN otherwise.
    ini_residual : float
        OPT: largest residual of the initial-trajectory equations.
    predicted_inputs, predicted_outputs : ndarray or None
        The solution's sequences (position outputs).
    """

    t: int
    active_set: int
    switched: bool
    outside_set: bool
    status: str
    fallback: str | None
    action: FloatArray
    betas: FloatArray | None
    solve_time: float
    setup_time: float
    total_time: float
    objective: float
    primal_residual: float
    iterations: int
    sigma_norm: float = float("nan")
    ini_residual: float = 0.0
    predicted_inputs: FloatArray | None = None
    predicted_outputs: FloatArray | None = None


def read_output(observation: Any, output: ArrayLike | None, info: dict[str, Any] | None,
                obs_to_output: Callable[[Any], ArrayLike] | None, n_y: int) -> FloatArray:
    """The measured output ``y_t`` (n_y,) of a ``predict`` call.

    Taken, in this order, from ``output``, ``info["output"]``, ``obs_to_output(observation)``,
    ``observation["output"]`` (dict observations) or the observation itself.

    Raises
    ------
    TrackerConfigError
        If the result does not have ``n_y`` entries.
    """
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
    if y.shape != (n_y,):
        raise TrackerConfigError(
            f"the output must have {n_y} entries, got shape {y.shape}: pass "
            "predict(obs, output=info['output']) or obs_to_output=... to the tracker"
        )
    return y
