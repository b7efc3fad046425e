"""What the safety filter remembers within an episode: its initial trajectory and its plan.

* ``theta = [u_ini; y_ini]``: the last ``T_ini`` applied inputs and the last ``T_ini`` outputs,
  ending with the current output ``y_t`` (DeePC's initial trajectory). After a reset the robot
  is taken to have rested at ``y_0`` under the stop input before ``t = 0``.
* The last certified plan: inputs ``u_{0..N-1}`` and predicted positions ``y_{1..N}``, and its
  age (steps since it was certified). When no QP is solved, the fallback chain applies the plan
  shifted by its age (``"shifted"``: it is still certified, exact data) and, once it is used up,
  the stop input (``"stop"``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.control.fallback import FallbackChain

__all__ = ["FilterEpisode"]


class FilterEpisode:
    """The filter's initial trajectory ``theta``, current output and last certified plan.

    Parameters
    ----------
    T_ini, N : int
        Initial-trajectory length and prediction horizon.
    n_y : int
        Output dimension.
    stop_input : ndarray, shape (n_u,)
        The equilibrium input.
    """

    def __init__(self, T_ini: int, N: int, n_y: int, stop_input: FloatArray) -> None:  # noqa: N803
        self.T_ini, self.N, self.n_y = T_ini, N, n_y
        self.stop_input = stop_input
        self.n_u = stop_input.size
        self.chain = FallbackChain(stop_input, horizon=N)
        self.reset(None)

    def reset(self, y: FloatArray | None) -> None:
        """At rest at ``y`` under the stop input (``y`` None: no output yet); no plan."""
        Ti, nu = self.T_ini, self.n_u
        self.theta = np.zeros((nu + self.n_y) * Ti)
        self.theta[: nu * Ti] = np.tile(self.stop_input, Ti)
        if y is not None:
            self.theta[nu * Ti:] = np.tile(y, Ti)  # at rest at y before t = 0
        self.y = y
        self.chain.reset()
        self._views()

    def _views(self) -> None:
        """push()'s views of ``theta``: the moves ``(to, from)`` and the last input and output."""
        th, nu, ny, Ti = self.theta, self.n_u, self.n_y, self.T_ini  # noqa: N806
        nU = nu * Ti  # noqa: N806
        if nu == ny:  # both blocks shift by nu: one move (the seam is overwritten by u)
            self._moves = [(th[:-nu], th[nu:])]
        else:
            self._moves = [(th[: nU - nu], th[nu:nU]), (th[nU: nU + ny * (Ti - 1)], th[nU + ny:])]
        self._u_last, self._y_last = th[nU - nu: nU], th[nU + ny * (Ti - 1):]

    def push(self, u: FloatArray, y: FloatArray) -> None:
        """Append the applied input ``u`` and the new output ``y`` (the oldest sample drops)."""
        for to, fro in self._moves:
            to[...] = fro
        self._u_last[...] = u
        self._y_last[...] = y
        self.y = y

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled: the views of ``theta`` again (numpy does not keep views)."""
        self.__dict__.update(state)
        self._views()

    def replace_output(self, y: FloatArray) -> None:
        """Make ``y`` the current output (the last sample of ``theta``)."""
        if self.y is not None and y.tolist() == self.y.tolist():  # = np.array_equal, cheaper
            return
        self.theta[-self.n_y:] = y
        self.y = y

    @property
    def plan_u(self) -> FloatArray | None:
        """Inputs of the last certified plan (None before the first one)."""
        return self.chain.plan

    @property
    def plan_y(self) -> FloatArray | None:
        """Predicted positions of the last certified plan."""
        return self.chain.plan_outputs

    @property
    def age(self) -> int:
        """Steps since the plan was certified."""
        return self.chain.age

    def keep(self, u: FloatArray, y: FloatArray) -> None:
        """A newly certified plan (age 1: its first input is applied now)."""
        self.chain.accept(u, y)

    def tail(self, p: FloatArray) -> FloatArray:
        """``p`` and the positions of the plan not yet reached, shape (k, n_pos)."""
        y, start = self.tail_rows()
        if y is None:
            return p[None]
        return np.concatenate((p[None], y[start:]))

    def tail_rows(self) -> tuple[FloatArray | None, int]:
        """``(y, start)``: the plan's positions and the first not yet reached (:meth:`tail`).

        ``y`` is None before the first plan; ``y[start:]`` may be empty (the plan is used up).
        """
        ch = self.chain
        return ch.plan_outputs, max(ch.age - 1, 0)

    def fallback(self) -> tuple[FloatArray, str]:
        """The next input of the fallback chain and its kind (``"shifted"`` or ``"stop"``)."""
        return self.chain.next()
