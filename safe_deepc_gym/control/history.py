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
        T, nu, ny = self.T_ini, self.n_u, self.n_y
        # the window in theta's layout: [u_ini; the T_ini outputs of theta] (theta is its copy);
        # the other output (y_{t-T_ini} with output_shift=1, y_t with 0) beside it
        self._buf = np.empty(T * nu + T * ny)
        self._u = self._buf[: T * nu].reshape(T, nu)
        self._yw = self._buf[T * nu:].reshape(T, ny)
        self._yx = np.empty(ny)
        self._started = False
        self.pending: FloatArray | None = None
        self.fresh = False
        self.online_u: list[FloatArray] = []
        self.online_y: list[FloatArray] = []

    @property
    def started(self) -> bool:
        """Whether the window holds a trajectory."""
        return self._started

    @property
    def u(self) -> FloatArray | None:
        """``u_ini`` (T_ini, n_u), a view of the window (``None`` before the first output)."""
        return self._u if self._started else None

    @property
    def y(self) -> FloatArray | None:
        """``y_{t-T_ini..t}`` (T_ini + 1, n_y), a copy (``None`` before the first output)."""
        if not self._started:
            return None
        pair = (self._yx[None], self._yw) if self.output_shift == 1 else (self._yw, self._yx[None])
        return np.concatenate(pair)

    def init(self, y: FloatArray, stop_input: FloatArray) -> None:
        """Start at ``y``, assuming the system rested there under ``stop_input`` before."""
        self._u[:] = stop_input
        self._yw[:] = y
        self._yx[:] = y
        self._started = True
        self.online_y = [y]
        self.online_u = []

    def push(self, u: FloatArray | None, y: FloatArray | None) -> None:
        """Shift in the input ``u`` and/or the output ``y``."""
        if u is not None and self._started:
            w = self._u
            w[:-1] = w[1:]
            w[-1] = u
            if self.record:
                self.online_u.append(u)
        if y is not None and self._started:
            w = self._yw
            if self.output_shift == 1:  # the oldest output leaves theta
                self._yx[:] = w[0]
                w[:-1] = w[1:]
                w[-1] = y
            else:  # the current output enters theta
                w[:-1] = w[1:]
                w[-1] = self._yx
                self._yx[:] = y
            if self.record:
                self.online_y.append(y)

    def measure(self, y: FloatArray, stop_input: FloatArray) -> None:
        """Record the current output ``y_t`` (completes the pending transition, if any)."""
        if not self._started:
            self.init(y, stop_input)
        elif self.pending is not None:
            self.push(self.pending, y)
        elif self.output_shift == 1:  # after set_history/observe, or measured twice: replace
            self._yw[-1] = y
        else:
            self._yx[:] = y
        self.fresh = False

    def set(self, u_ini: ArrayLike, y_ini: ArrayLike) -> None:
        """Replace the window: ``u_ini`` (T_ini, n_u), ``y_ini`` (T_ini + 1, n_y)."""
        u = np.asarray(u_ini, dtype=np.float64).reshape(self.T_ini, self.n_u)
        y = np.asarray(y_ini, dtype=np.float64).reshape(self.T_ini + 1, self.n_y)
        self._u[:] = u
        if self.output_shift == 1:
            self._yx[:], self._yw[:] = y[0], y[1:]
        else:
            self._yw[:], self._yx[:] = y[:-1], y[-1]
        self._started = True
        self.pending = None
        self.fresh = True

    def observe(self, u: FloatArray, y: FloatArray, stop_input: FloatArray) -> None:
        """Record a transition: ``u`` applied, then ``y`` measured (shapes checked by caller)."""
        if not self._started:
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
        if not self._started:
            raise ValueError("the history is empty: measure an output (or set_history) first")
        return self._buf.copy()  # = concatenate((u.ravel(), y[1:] or y[:-1] .ravel()))
