"""Input-output data sets: the :class:`IOData` container and the package's data exceptions.

An :class:`IOData` holds one or several *experiments* (contiguous trajectories) of an unknown
system.
The samples of all experiments are stored concatenated in ``u`` (T, n_u) and ``y`` (T, n_y); the
tuple ``starts`` gives the first sample index of every experiment. Hankel matrices built from a
multi-experiment data set are *mosaic* Hankel matrices: the Hankel matrices of the experiments side
by side, so that no column straddles two experiments (see :mod:`safe_deepc_gym.data.hankel`).

Sample alignment: ``u[t]`` is the input applied at time ``t`` and ``y[t]`` the output measured at
time ``t`` *before* ``u[t]`` acts (``y_t = C x_t + D u_t``). For the usual strictly proper robots
(``D = 0``) the measured ``y[t]`` does not depend on ``u[t]``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray

__all__ = [
    "DataError",
    "DataFormatError",
    "DataLengthError",
    "CollectionError",
    "ExcitationError",
    "IOData",
    "LagError",
]


class DataError(ValueError):
    """Base class of the errors raised for invalid or insufficient input-output data."""


class DataLengthError(DataError):
    """The data set is too short for the requested Hankel depth (length condition of Sec. 5.1)."""


class ExcitationError(DataError):
    """The input data is not persistently exciting of the required order (Definition 2.1)."""


class LagError(DataError):
    """``T_ini`` is below the lag of the system detected from exact (noise-free) data."""


class CollectionError(DataError):
    """The env ended too often during data collection (the excitation left the free space)."""


class DataFormatError(DataError):
    """A saved data file is corrupted, of an unknown format version, or has inconsistent shapes."""


def _as_2d(name: str, value: ArrayLike) -> FloatArray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise DataError(f"{name} must be numeric, got {type(value).__name__}") from e
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise DataError(
            f"{name} must have shape (T, n) (or (T,) for a single channel), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[:5].tolist()
        raise DataError(f"{name} has non-finite entries at (row, col) {bad}: clean the data")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class IOData:
    """Input-output trajectories of an unknown system (one or several experiments).

    Parameters
    ----------
    u : array_like, shape (T, n_u)
        Applied inputs, all experiments concatenated.
    y : array_like, shape (T, n_y)
        Measured outputs, aligned with ``u`` (``y[t]`` measured before ``u[t]`` acts).
    dt : float, optional
        Sampling period in seconds (``nan`` if unknown).
    starts : sequence of int, optional
        First sample index of every experiment; ``(0,)`` (one experiment) by default. Strictly
        increasing, first entry 0, all below ``T``.
    metadata : mapping, optional
        JSON-serialisable information (signal, seed, environment id, ...).

    Raises
    ------
    DataError
        (a ``ValueError``) on shape mismatches, non-finite samples or invalid ``starts``.

    Examples
    --------
    >>> import numpy as np
    >>> d = IOData(np.zeros((10, 2)), np.ones((10, 3)), dt=0.1)
    >>> d.T, d.n_u, d.n_y, d.n_experiments
    (10, 2, 3, 1)
    """

    u: FloatArray
    y: FloatArray
    dt: float = float("nan")
    starts: tuple[int, ...] = (0,)
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        u = _as_2d("u", self.u)
        y = _as_2d("y", self.y)
        if u.shape[0] != y.shape[0]:
            raise DataError(
                f"u and y must have the same number of samples, got u {u.shape} and y {y.shape}"
            )
        if u.shape[0] == 0:
            raise DataError("the data set is empty (T = 0): collect at least one sample")
        try:
            dt = float(self.dt)
        except (TypeError, ValueError) as e:
            raise DataError(f"dt must be a float, got {self.dt!r}") from e
        if not (np.isnan(dt) or dt > 0.0):
            raise DataError(f"dt must be positive (or nan if unknown), got {dt}")
        starts = tuple(int(s) for s in self.starts)
        if not starts or starts[0] != 0:
            raise DataError(f"starts must begin with 0, got {starts}")
        if any(b <= a for a, b in zip(starts, starts[1:], strict=False)) or starts[-1] >= len(u):
            raise DataError(
                f"starts must be strictly increasing and below T={len(u)}, got {starts}"
            )
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "metadata", dict(self.metadata))

    # ------------------------------------------------------------------ sizes
    @property
    def T(self) -> int:  # noqa: N802 - the paper's symbol
        """Total number of samples (all experiments)."""
        return int(self.u.shape[0])

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return int(self.u.shape[1])

    @property
    def n_y(self) -> int:
        """Number of outputs."""
        return int(self.y.shape[1])

    @property
    def n_experiments(self) -> int:
        """Number of experiments (contiguous trajectories)."""
        return len(self.starts)

    @property
    def lengths(self) -> tuple[int, ...]:
        """Number of samples of every experiment."""
        ends = (*self.starts[1:], self.T)
        return tuple(e - s for s, e in zip(self.starts, ends, strict=True))

    @property
    def episodes(self) -> tuple[IOData, ...]:
        """The experiments as single-experiment :class:`IOData` objects."""
        ends = (*self.starts[1:], self.T)
        return tuple(
            IOData(self.u[s:e], self.y[s:e], self.dt, (0,), {**self.metadata, "experiment": i})
            for i, (s, e) in enumerate(zip(self.starts, ends, strict=True))
        )

    def segments(self) -> list[tuple[FloatArray, FloatArray]]:
        """Return ``[(u_i, y_i), ...]`` array views of the experiments (no copies)."""
        ends = (*self.starts[1:], self.T)
        return [(self.u[s:e], self.y[s:e]) for s, e in zip(self.starts, ends, strict=True)]

    # ------------------------------------------------------------ combination
    @classmethod
    def concatenate(cls, datasets: Sequence[IOData], metadata: Mapping[str, Any] | None = None
                    ) -> IOData:
        """Join data sets as separate experiments (mosaic data).

        Parameters
        ----------
        datasets : sequence of IOData
            Same ``n_u``, ``n_y`` (and ``dt`` if known).
        metadata : mapping, optional
            Metadata of the result (default: the first data set's).

        Returns
        -------
        IOData
            All experiments of all data sets, in order.
        """
        if not datasets:
            raise DataError("concatenate needs at least one IOData")
        first = datasets[0]
        for i, d in enumerate(datasets):
            if (d.n_u, d.n_y) != (first.n_u, first.n_y):
                raise DataError(
                    f"data set {i} has (n_u, n_y) = {(d.n_u, d.n_y)}, expected "
                    f"{(first.n_u, first.n_y)}: all experiments must come from the same system"
                )
            if not (np.isnan(d.dt) or np.isnan(first.dt) or np.isclose(d.dt, first.dt)):
                raise DataError(f"data set {i} has dt={d.dt}, expected {first.dt}")
        starts: list[int] = []
        offset = 0
        for d in datasets:
            starts.extend(offset + s for s in d.starts)
            offset += d.T
        return cls(
            np.concatenate([d.u for d in datasets]),
            np.concatenate([d.y for d in datasets]),
            first.dt,
            tuple(starts),
            dict(first.metadata if metadata is None else metadata),
        )

    def append_experiment(self, u: ArrayLike, y: ArrayLike) -> IOData:
        """Return a new data set with ``(u, y)`` added as a separate experiment."""
        new = IOData(_as_2d("u", u), _as_2d("y", y), self.dt)
        return IOData.concatenate([self, new], metadata=self.metadata)

    def __repr__(self) -> str:
        return (
            f"IOData(T={self.T}, n_u={self.n_u}, n_y={self.n_y}, dt={self.dt}, "
            f"experiments={self.n_experiments})"
        )
