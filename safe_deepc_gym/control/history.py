"""The initial trajectory ``(u_ini, y_ini)`` of a DeePC controller, kept as a sliding window.

The window holds the ``T_ini`` last inputs ``u_{t-T_ini}, ..., u_{t-1}`` and the ``T_ini + 1``
last outputs ``y_{t-T_ini}, ..., y_t`` (the last row the current output). With
``output_shift=1`` the parameter of the predictor is ``theta = [u_ini; y_{t-T_ini+1..t}]`` (the
current output is part of ``y_ini``), with ``output_shift=0`` it is ``[u_ini; y_{t-T_ini..t-1}]``
(see :mod:`safe_deepc_gym.control.deepc.model`). Before the first measurement the system is
assumed at rest at ``y_0`` under the stop input.

The window also remembers the input returned by the controller (``pending``): the next output
completes that transition unless :meth:`IOHistory.observe` reports another applied input.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray

__all__ = ["IOHistory"]


class IOHistory:
    """Sliding ``(u_ini, y_ini)`` window (module docstring).

    Parameters
    ----------
    T_ini, n_u, n_y : int
        Window length and signal sizes.
    output_shift : {1, 0}
        Which outputs enter ``theta`` (module docstring).
    record : bool
        Also keep every pushed sample of the episode (:attr:`online_u`, :attr:`online_y`, for an
        online data refresh).
    """

    def __init__(self, T_ini: int, n_u: int, n_y: int, *,  # noqa: N803
                 output_shift: int = 1, record: bool = False) -> None:
        self.T_ini, self.n_u, self.n_y = int(T_ini), int(n_u), int(n_y)
        self.output_shift = int(output_shift)
        self.record = bool(record)
        self.reset()

    def reset(self) -> None:
        """Empty the window (a new episode)."""
        self.u: FloatArray | None = None
        self.y: FloatArray | None = None
        self.pending: FloatArray | None = None
        self.fresh = False
        self.online_u: list[FloatArray] = []
        self.online_y: list[FloatArray] = []

    @property
    def started(self) -> bool:
        """Whether the window holds a trajectory."""
        return self.y is not None

    def init(self, y: FloatArray, stop_input: FloatArray) -> None:
        """Start at ``y``, assuming the system rested there under ``stop_input`` before."""
        self.u = np.tile(stop_input, (self.T_ini, 1))
        self.y = np.tile(y, (self.T_ini + 1, 1))
        self.online_y = [y]
        self.online_u = []

    def push(self, u: FloatArray | None, y: FloatArray | None) -> None:
        """Shift in the input ``u`` and/or the output ``y``."""
        if u is not None and self.u is not None:
            self.u[:-1] = self.u[1:]
            self.u[-1] = u
            if self.record:
                self.online_u.append(u)
        if y is not None and self.y is not None:
            self.y[:-1] = self.y[1:]
            self.y[-1] = y
            if self.record:
                self.online_y.append(y)

    def measure(self, y: FloatArray, stop_input: FloatArray) -> None:
        """Record the current output ``y_t`` (completes the pending transition, if any)."""
        if self.y is None:
            self.init(y, stop_input)
        elif self.pending is not None:
            self.push(self.pending, y)
        else:  # after set_history/observe, or measured twice: replace the current output
            self.y[-1] = y
        self.fresh = False

    def set(self, u_ini: ArrayLike, y_ini: ArrayLike) -> None:
        """Replace the window: ``u_ini`` (T_ini, n_u), ``y_ini`` (T_ini + 1, n_y)."""
        u = np.asarray(u_ini, dtype=np.float64).reshape(self.T_ini, self.n_u)
        y = np.asarray(y_ini, dtype=np.float64).reshape(self.T_ini + 1, self.n_y)
        self.u, self.y = u.copy(), y.copy()
        self.pending = None
        self.fresh = True

    def observe(self, u: FloatArray, y: FloatArray, stop_input: FloatArray) -> None:
        """Record a transition: ``u`` applied, then ``y`` measured (shapes checked by caller)."""
        if self.y is None:
            self.init(y, stop_input)
            self.fresh = True
            return
        self.push(u, y)
        self.pending = None
        self.fresh = True

    def online_experiment(self, min_length: int) -> tuple[FloatArray, FloatArray] | None:
        """The recorded episode as an experiment ``(u, y)`` (``None`` if shorter than given)."""
        n = min(len(self.online_u), len(self.online_y) - 1)
        if n < min_length:
            return None
        return np.array(self.online_u[-n:]), np.array(self.online_y[-n - 1: -1])

    def theta(self) -> FloatArray:
        """``theta = [u_ini; y_ini]`` of the window (physical units).

        Raises
        ------
        ValueError
            Before the first output.
        """
        if self.u is None or self.y is None:
            raise ValueError("the history is empty: measure an output (or set_history) first")
        yi = self.y[1:] if self.output_shift == 1 else self.y[:-1]
        # the flat views joined: the same copy as concatenate(..., axis=None), a third cheaper
        return np.concatenate((self.u.ravel(), yi.ravel()))
