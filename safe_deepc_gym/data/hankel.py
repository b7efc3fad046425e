"""Block-Hankel, Page and mosaic Hankel matrices and the DeePC split (Sec. 2.1, 5.1).

For a trajectory ``w`` of shape (T, n) and a depth ``L`` the block-Hankel matrix is

    H_L(w) = [[w_1, w_2, ..., w_{T-L+1}],
              [w_2, w_3, ..., w_{T-L+2}],
              ...
              [w_L, w_{L+1}, ..., w_T]]          shape (n L, T - L + 1),

each column a window of ``L`` consecutive samples stacked sample after sample. The Page matrix uses
non-overlapping windows (columns ``w_{jL+1..(j+1)L}``), and the mosaic Hankel matrix of several
experiments is the horizontal concatenation of their Hankel (or Page) matrices.

:func:`hankel_blocks` splits the data into ``U_p, Y_p, U_f, Y_f`` (Sec. 5.1). Two output indexings
are supported (``output_shift``):

* ``output_shift=0`` (the paper's): column ``j`` holds ``u_{j..j+T_ini+N-1}`` and
  ``y_{j..j+T_ini+N-1}``; ``Y_p`` are the ``T_ini`` past outputs ``y_{t-T_ini..t-1}`` and
  ``Y_f`` the predictions ``y_{0..N-1|t}`` (the current output is predicted, not used).
* ``output_shift=1`` (default of the controllers, for strictly proper systems ``D = 0``): the
  output windows are shifted one step, column ``j`` holds ``u_{j..j+T_ini+N-1}`` and
  ``y_{j+1..j+T_ini+N}``; ``Y_p`` holds ``y_{t-T_ini+1..t}`` (it *includes the measured current
  output* ``y_t``) and ``Y_f`` the predictions ``y_{1..N|t}`` after the inputs ``u_{0..N-1|t}``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data.iodata import DataError, DataLengthError, IOData

__all__ = [
    "HankelBlocks",
    "hankel_blocks",
    "hankel_matrix",
    "mosaic_hankel",
    "page_matrix",
]


def _traj(w: ArrayLike, name: str = "w") -> FloatArray:
    arr = np.asarray(w, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise DataError(f"{name} must have shape (T, n), got {arr.shape}")
    return arr


def hankel_matrix(w: ArrayLike, L: int) -> FloatArray:  # noqa: N803 - the paper's symbol
    """Block-Hankel matrix ``H_L(w)`` of depth ``L`` (Sec. 2.1).

    Parameters
    ----------
    w : array_like, shape (T, n) or (T,)
        Trajectory, one sample per row.
    L : int
        Depth (number of block rows), ``1 <= L <= T``.

    Returns
    -------
    ndarray, shape (n L, T - L + 1)
        Column ``j`` is ``[w_j; w_{j+1}; ...; w_{j+L-1}]``.

    Raises
    ------
    DataLengthError
        If ``L`` is not in ``[1, T]``.
    """
    arr = _traj(w)
    T, n = arr.shape
    if not 1 <= int(L) <= T:
        raise DataLengthError(
            f"Hankel depth L={L} must be in [1, T] with T={T} samples: collect more data or "
            "reduce T_ini + N"
        )
    L = int(L)
    cols = T - L + 1
    # windows[j, k, :] = arr[j + k]  ->  H[k*n + i, j] = arr[j + k, i]
    win = np.lib.stride_tricks.sliding_window_view(arr, (L, n))[:, 0]  # (cols, L, n)
    return np.ascontiguousarray(win.reshape(cols, L * n).T)


def page_matrix(w: ArrayLike, L: int) -> FloatArray:  # noqa: N803
    """Page matrix of depth ``L``: non-overlapping windows of ``L`` samples as columns.

    Parameters
    ----------
    w : array_like, shape (T, n)
        Trajectory.
    L : int
        Depth; the trailing ``T mod L`` samples are dropped.

    Returns
    -------
    ndarray, shape (n L, T // L)
    """
    arr = _traj(w)
    T, n = arr.shape
    if not 1 <= int(L) <= T:
        raise DataLengthError(f"Page depth L={L} must be in [1, T] with T={T} samples")
    L = int(L)
    cols = T // L
    return np.ascontiguousarray(arr[: cols * L].reshape(cols, L * n).T)


def mosaic_hankel(
    trajectories: Sequence[ArrayLike], L: int, kind: Literal["hankel", "page"] = "hankel"  # noqa: N803
) -> FloatArray:
    """Mosaic Hankel (or Page) matrix of several experiments: their matrices side by side.

    Experiments shorter than ``L`` contribute no column and are skipped.

    Parameters
    ----------
    trajectories : sequence of array_like, each (T_i, n)
        The experiments (same ``n``).
    L : int
        Depth.
    kind : {"hankel", "page"}
        Matrix type per experiment.

    Returns
    -------
    ndarray, shape (n L, sum_i cols_i)

    Raises
    ------
    DataLengthError
        If no experiment has ``L`` samples.
    """
    if kind not in ("hankel", "page"):
        raise DataError(f"kind must be 'hankel' or 'page', got {kind!r}")
    build = hankel_matrix if kind == "hankel" else page_matrix
    blocks = [build(w, L) for w in trajectories if _traj(w).shape[0] >= L]
    if not blocks:
        lengths = [_traj(w).shape[0] for w in trajectories]
        raise DataLengthError(
            f"no experiment has at least L={L} samples (lengths {lengths}): collect longer "
            "experiments or reduce T_ini + N"
        )
    return np.hstack(blocks)


@dataclass(frozen=True)
class HankelBlocks:
    """The DeePC data matrices ``U_p, Y_p, U_f, Y_f`` (Sec. 5.1).

    Attributes
    ----------
    Up, Yp, Uf, Yf : ndarray
        Shapes (n_u T_ini, K), (n_y T_ini, K), (n_u N, K), (n_y N, K) with ``K`` columns.
    T_ini, N, n_u, n_y : int
        Sizes.
    output_shift : int
        0 or 1, see the module docstring.
    kind : str
        "hankel" or "page".
    """

    Up: FloatArray
    Yp: FloatArray
    Uf: FloatArray
    Yf: FloatArray
    T_ini: int
    N: int
    n_u: int
    n_y: int
    output_shift: int
    kind: str

    @property
    def n_cols(self) -> int:
        """Number of columns ``K`` (``kappa = T - T_ini - N + 1`` for one Hankel experiment)."""
        return int(self.Up.shape[1])

    def stacked(self) -> FloatArray:
        """``[U_p; Y_p; U_f; Y_f]`` stacked (shape ((n_u + n_y)(T_ini + N), K))."""
        return np.vstack([self.Up, self.Yp, self.Uf, self.Yf])


def hankel_blocks(
    data: IOData,
    T_ini: int,  # noqa: N803
    N: int,  # noqa: N803
    *,
    kind: Literal["hankel", "page"] = "hankel",
    output_shift: int = 0,
) -> HankelBlocks:
    """Build the (mosaic) Hankel matrices of ``data`` and split them into ``U_p, Y_p, U_f, Y_f``.

    Parameters
    ----------
    data : IOData
        One or several experiments; each contributes its own Hankel columns (mosaic).
    T_ini, N : int
        Initial-trajectory length and prediction horizon (``T_ini >= 1``, ``N >= 1``).
    kind : {"hankel", "page"}
        Hankel (overlapping windows) or Page (non-overlapping) matrix.
    output_shift : {0, 1}
        Output indexing, see the module docstring (1 uses ``y`` shifted one step).

    Returns
    -------
    HankelBlocks

    Raises
    ------
    DataLengthError
        If no experiment is long enough for a column.
    """
    if int(T_ini) < 1 or int(N) < 1:
        raise DataError(f"T_ini and N must be >= 1, got T_ini={T_ini}, N={N}")
    if output_shift not in (0, 1):
        raise DataError(f"output_shift must be 0 or 1, got {output_shift}")
    T_ini, N = int(T_ini), int(N)
    L = T_ini + N
    us, ys = [], []
    for u, y in data.segments():
        if output_shift:
            u, y = u[:-1], y[1:]
        if u.shape[0] >= L:
            us.append(u)
            ys.append(y)
    if not us:
        need = L + output_shift
        raise DataLengthError(
            f"no experiment has the {need} samples needed for one column with T_ini={T_ini}, "
            f"N={N} (experiment lengths {data.lengths}): collect longer experiments"
        )
    Hu = mosaic_hankel(us, L, kind)
    Hy = mosaic_hankel(ys, L, kind)
    nu, ny = data.n_u, data.n_y
    return HankelBlocks(
        Up=Hu[: nu * T_ini],
        Yp=Hy[: ny * T_ini],
        Uf=Hu[nu * T_ini :],
        Yf=Hy[ny * T_ini :],
        T_ini=T_ini,
        N=N,
        n_u=nu,
        n_y=ny,
        output_shift=output_shift,
        kind=kind,
    )
