"""The fallback chain of a predictive controller: never crash the loop, never be silent.

When the QP of a step is not solved (or its solution is rejected), the controller applies the
*previous certified input sequence shifted* by the number of steps since it was computed
(``u_{k|t-k}``: the plan it committed to, which keeps the constraints satisfied for an exact
model), while that sequence lasts, and then the *stop input* (e.g. zeros: the robot stops).
Every use is counted; the caller reports it (diagnostics, warnings).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray

__all__ = ["FallbackChain", "FallbackKind"]

FallbackKind = Literal["shifted", "stop"]


class FallbackChain:
    """Shifted previous certified sequence, then the stop input (module docstring).

    Parameters
    ----------
    stop_input : array_like (n_u,)
        The last resort input.
    horizon : int, optional
        Number of usable inputs of a certified sequence (default: its length).

    Attributes
    ----------
    plan : ndarray (N, n_u) or None
        The last certified input sequence (``plan[0]`` was applied when it was accepted).
    plan_outputs : ndarray or None
        Its predicted outputs, if given to :meth:`accept`.
    age : int
        Steps since the plan was accepted (the next shifted input is ``plan[age]``).
    n_shifted, n_stop : int
        Uses of each fallback since construction (not reset by :meth:`reset`).
    """

    def __init__(self, stop_input: ArrayLike, horizon: int | None = None) -> None:
        self.stop_input = np.asarray(stop_input, dtype=np.float64).ravel()
        self.horizon = None if horizon is None else int(horizon)
        self.n_shifted = 0
        self.n_stop = 0
        self.reset()

    def reset(self) -> None:
        """Forget the certified sequence (a new episode); the counters are kept."""
        self.plan: FloatArray | None = None
        self.plan_outputs: FloatArray | None = None
        self.age = 1

    def accept(self, inputs: FloatArray, outputs: FloatArray | None = None) -> None:
        """Store a new certified sequence whose first input is applied now."""
        self.plan = inputs
        self.plan_outputs = outputs
        self.age = 1

    def next(self) -> tuple[FloatArray, FallbackKind]:
        """The fallback input of this step and which kind it is (counted)."""
        plan = self.plan
        n = 0 if plan is None else (plan.shape[0] if self.horizon is None else self.horizon)
        if plan is not None and self.age < n:
            u = plan[self.age].copy()
            self.age += 1
            self.n_shifted += 1
            return u, "shifted"
        self.n_stop += 1
        return self.stop_input.copy(), "stop"

    @property
    def n_fallbacks(self) -> int:
        """Total uses of either fallback."""
        return self.n_shifted + self.n_stop
