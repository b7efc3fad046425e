"""Data sufficiency checks: length condition, persistency of excitation (Def. 2.1), lag detection.

* :func:`required_length` -- the length condition ``T >= (n_u + 1)(T_ini + N + n_x) - 1`` of
  Sec. 5.1 (for mosaic data: the Hankel matrix of depth ``T_ini + N + n_x`` needs at least as many
  columns as rows, ``sum_i (T_i - L + 1) >= n_u L``).
* :func:`check_persistency_of_excitation` -- ``H_L(u)`` of full row rank with
  ``L = T_ini + N + n_x`` (Assumption 5.1).
* :func:`check_lag` -- on exact (noise-free) LTI data, ``Y_f`` must lie in the row space of
  ``[U_p; Y_p; U_f]``; otherwise ``T_ini`` is below the lag and the predictions are not unique.
  Noisy data make every Hankel matrix full rank, so the test is skipped there (it cannot detect
  anything and must not cry wolf).

All failures raise subclasses of ``ValueError`` (:class:`~safe_deepc_gym.data.iodata.DataError`)
naming the ranks and sizes and what to change.
"""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data.hankel import HankelBlocks, mosaic_hankel
from safe_deepc_gym.data.iodata import (
    DataError,
    DataLengthError,
    ExcitationError,
    IOData,
    LagError,
)

__all__ = [
    "check_int",
    "min_data_length",
    "select_rank",
    "ZERO_CHANNEL_RTOL",
    "channel_scale",
    "check_data",
    "check_lag",
    "check_length",
    "check_persistency_of_excitation",
    "estimate_order",
    "numerical_rank",
    "required_length",
]

#: Default relative singular-value threshold of the numerical rank (on channel-normalised data).
DEFAULT_RANK_RTOL = 1e-8


def numerical_rank(M: ArrayLike, rtol: float = DEFAULT_RANK_RTOL) -> tuple[int, FloatArray]:  # noqa: N803
    """Numerical rank of ``M`` and its singular values (``s_i > rtol * s_max`` counted).

    Parameters
    ----------
    M : array_like, shape (m, n)
        Matrix.
    rtol : float
        Relative threshold.

    Returns
    -------
    rank : int
    s : ndarray
        Singular values, descending.
    """
    A = np.asarray(M, dtype=np.float64)
    if A.size == 0:
        return 0, np.zeros(0)
    # the Gram matrix of the short side is cheap for the wide Hankel matrices used here
    if A.shape[1] > 4 * A.shape[0]:
        ev = np.linalg.eigvalsh(A @ A.T)[::-1]
        s = np.sqrt(np.clip(ev, 0.0, None))
        # the Gram matrix squares the condition number: be no stricter than sqrt(eps)
        rtol = max(rtol, 1e-7)
    else:
        s = np.linalg.svd(A, compute_uv=False)
    if s.size == 0 or s[0] == 0.0:
        return 0, s
    return int(np.sum(s > rtol * s[0])), s


#: A channel whose RMS is at most this fraction of the largest RMS of its group (inputs or
#: outputs) is treated as zero by the normalisations: left unscaled instead of blown up to unit
#: size (e.g. the round-off yaw, 1e-17, of a quadcopter that never yaws would add spurious ranks).
ZERO_CHANNEL_RTOL = 1e-12


def channel_scale(rms: ArrayLike) -> FloatArray:
    """Per-channel normalisation scale from RMS values.

    Parameters
    ----------
    rms : array_like, shape (n,)
        Root mean square of each channel.

    Returns
    -------
    ndarray, shape (n,)
        The RMS, or 1 for a channel that is zero or round-off (RMS ``<= ZERO_CHANNEL_RTOL``
        times the largest one).
    """
    r = np.asarray(rms, dtype=np.float64)
    big = float(r.max()) if r.size else 0.0
    if not big > 0.0:
        return np.ones_like(r)
    return np.where(r > ZERO_CHANNEL_RTOL * big, r, 1.0)


def _channel_scale(w: FloatArray) -> FloatArray:
    return channel_scale(np.sqrt(np.mean(w**2, axis=0)))


def check_int(name: str, value: Any, minimum: int, fix: str = "", *,
              integral_floats: bool = False, error: type[ValueError] = DataError) -> int:
    """``value`` as an ``int``, or ``error`` unless it is an integer >= ``minimum``.

    Python and numpy integers are accepted; bools, strings and (unless ``integral_floats``,
    which converts ``10.0`` to ``10``) floats are not; NaN, infinities and fractions never.

    Parameters
    ----------
    name : str
        The argument's name (in the message).
    value : object
        The argument.
    minimum : int
        Smallest admissible value.
    fix : str
        How to fix it (appended to the message).
    integral_floats : bool
        Accept floats that are whole numbers.
    error : ValueError subclass
        The caller's error type (:class:`DataError` by default).
    """
    ok = isinstance(value, numbers.Integral | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok and integral_floats and isinstance(value, float | np.floating):
        ok = bool(np.isfinite(value)) and float(value).is_integer()
    if not ok or int(value) < minimum:
        kind = "" if ok else f" (a {type(value).__name__})"
        raise error(f"{name} must be an integer >= {minimum}, got {value!r}{kind}; "
                    f"{fix or f'pass e.g. {name}={max(minimum, 1)}'}")
    return int(value)


def _lengths(n_u: Any, T_ini: Any, N: Any, n_x: Any) -> tuple[int, int, int, int]:  # noqa: N803
    return (check_int("n_u", n_u, 1), check_int("T_ini", T_ini, 1),
            check_int("N", N, 1), check_int("n_x", n_x, 0))


def required_length(n_u: int, T_ini: int, N: int, n_x: int) -> int:  # noqa: N803
    """Minimal number of samples of one experiment, ``(n_u + 1)(T_ini + N + n_x) - 1``.

    Parameters
    ----------
    n_u, T_ini, N, n_x : int
        Number of inputs, initial length, horizon (integers >= 1) and (an upper bound of) the
        state dimension (an integer >= 0).

    Returns
    -------
    int

    Raises
    ------
    DataError
        If an argument is not an integer in its range.
    """
    n_u, T_ini, N, n_x = _lengths(n_u, T_ini, N, n_x)  # noqa: N806
    return (n_u + 1) * (T_ini + N + n_x) - 1


def min_data_length(n_u: int) -> int:
    """The shortest data :func:`~safe_deepc_gym.data.collect_data` accepts per episode.

    ``required_length(n_u, 1, 1, 1) = 3 (n_u + 1) - 1``: the length condition of Sec. 5.1 with
    its smallest terms (a past, a future and a state, ``T_ini = N = n_x = 1``); shorter data
    cannot give any DeePC predictor.
    """
    return required_length(n_u, 1, 1, 1)


def check_length(data: IOData, T_ini: int, N: int, n_x: int) -> None:  # noqa: N803
    """Raise :class:`DataLengthError` unless ``data`` is long enough (Sec. 5.1).

    For one experiment this is ``T >= (n_u + 1)(T_ini + N + n_x) - 1``; for mosaic data the
    equivalent column count ``sum_i max(T_i - L + 1, 0) >= n_u L`` with ``L = T_ini + N + n_x``.

    Parameters
    ----------
    data : IOData
    T_ini, N, n_x : int

    Raises
    ------
    DataLengthError
    """
    _, T_ini, N, n_x = _lengths(data.n_u, T_ini, N, n_x)  # noqa: N806
    L = T_ini + N + n_x
    cols = sum(max(T_i - L + 1, 0) for T_i in data.lengths)
    need_cols = data.n_u * L
    if cols < need_cols:
        need_T = required_length(data.n_u, T_ini, N, n_x)
        raise DataLengthError(
            f"data too short: T={data.T} samples in {data.n_experiments} experiment(s) "
            f"(lengths {data.lengths}) give {cols} Hankel columns of depth L=T_ini+N+n_x="
            f"{T_ini}+{N}+{n_x}={L}, but persistency of excitation needs at least n_u*L="
            f"{need_cols} columns, i.e. T >= (n_u+1)(T_ini+N+n_x)-1 = {need_T} for one "
            "experiment: collect more samples or reduce T_ini or N"
        )


def check_persistency_of_excitation(
    data: IOData | ArrayLike,
    order: int,
    *,
    rtol: float = DEFAULT_RANK_RTOL,
) -> int:
    """Check Definition 2.1: the (mosaic) ``H_order(u)`` has full row rank.

    Parameters
    ----------
    data : IOData or array_like (T, n_u)
        The data set (its experiments give a mosaic Hankel matrix) or an input trajectory.
    order : int
        Required order ``L`` (``T_ini + N + n_x`` for DeePC, Assumption 5.1).
    rtol : float
        Relative singular-value threshold of the numerical rank (inputs are channel-normalised
        first so that units do not matter).

    Returns
    -------
    int
        The rank (``= n_u * order``).

    Raises
    ------
    DataLengthError
        If there are fewer columns than rows (rank deficiency is then certain).
    ExcitationError
        If the rank is deficient.
    """
    if isinstance(data, IOData):
        segs = [u for u, _ in data.segments()]
    else:
        arr = np.asarray(data, dtype=np.float64)
        segs = [arr[:, None] if arr.ndim == 1 else arr]
    scale = _channel_scale(np.concatenate(segs))
    segs = [s / scale for s in segs]
    n_u = segs[0].shape[1]
    L = check_int("order", order, 1)
    cols = sum(max(s.shape[0] - L + 1, 0) for s in segs)
    rows = n_u * L
    if cols < rows:
        raise DataLengthError(
            f"H_{L}(u) has {rows} rows but only {cols} columns (T={sum(len(s) for s in segs)}): "
            f"it cannot have full row rank; collect at least (n_u+1)*{L}-1 = {(n_u + 1) * L - 1} "
            "samples per experiment or reduce the order"
        )
    Hu = mosaic_hankel(segs, L)
    rank, s = numerical_rank(Hu, rtol)
    if rank < rows:
        raise ExcitationError(
            f"input not persistently exciting of order L={L}: rank H_L(u) = {rank} < n_u*L = "
            f"{rows} (Hankel matrix {Hu.shape}, smallest singular values "
            f"{np.array2string(s[-3:], precision=3)} vs largest {s[0]:.3g}); use a richer "
            "excitation (signal='uniform' or 'prbs' with a short hold), more samples, or a "
            "smaller T_ini + N"
        )
    return rank


def estimate_order(data: IOData, L: int, *, rtol: float = DEFAULT_RANK_RTOL) -> int | None:  # noqa: N803
    """Estimate ``n_x`` from exact data: ``rank H_L([u; y]) - n_u L``.

    Parameters
    ----------
    data : IOData
    L : int
        Depth (at least the lag + 1 for a meaningful estimate).
    rtol : float

    Returns
    -------
    int or None
        The estimate, or ``None`` when the Hankel matrix has full rank (noisy or nonlinear data,
        no estimate possible).
    """
    L = check_int("L", L, 1)
    su = _channel_scale(data.u)
    sy = _channel_scale(data.y)
    segs = [np.hstack([u / su, y / sy]) for u, y in data.segments()]
    try:
        H = mosaic_hankel(segs, L)
    except DataLengthError:
        return None
    rank, _ = numerical_rank(H, rtol)
    if rank >= min(H.shape):
        return None
    return max(rank - data.n_u * int(L), 0)


def check_lag(blocks: HankelBlocks, *, rtol: float = DEFAULT_RANK_RTOL) -> bool:
    """Detect ``T_ini`` below the lag on exact data; raise :class:`LagError` if so.

    Parameters
    ----------
    blocks : HankelBlocks
    rtol : float

    Returns
    -------
    bool
        ``True`` if the test could be performed (exact, low-rank data) and passed, ``False``
        if the data are full rank (noisy) and nothing can be concluded.

    Raises
    ------
    LagError
        If ``Y_f`` is not a function of ``(U_p, Y_p, U_f)`` on exact data.
    """
    def rows_scaled(M: FloatArray, n: int) -> FloatArray:
        if M.shape[0] == 0:
            return M
        blk = M.reshape(-1, n, M.shape[1])
        rms = channel_scale(np.sqrt(np.mean(blk**2, axis=(0, 2))))
        return (blk / rms[None, :, None]).reshape(M.shape)

    Up = rows_scaled(blocks.Up, blocks.n_u)
    Uf = rows_scaled(blocks.Uf, blocks.n_u)
    Yp = rows_scaled(blocks.Yp, blocks.n_y)
    Yf = rows_scaled(blocks.Yf, blocks.n_y)
    full = np.vstack([Up, Yp, Uf, Yf])
    r_full, _ = numerical_rank(full, rtol)
    if r_full >= min(full.shape):
        return False
    r_past, _ = numerical_rank(np.vstack([Up, Yp, Uf]), rtol)
    if r_full > r_past:
        raise LagError(
            f"T_ini={blocks.T_ini} is below the lag of the system: on these exact data "
            f"rank [U_p; Y_p; U_f; Y_f] = {r_full} > rank [U_p; Y_p; U_f] = {r_past}, so the "
            f"{r_full - r_past} extra output directions of the prediction are not determined by "
            "the initial trajectory; increase T_ini (to at least the observability index, "
            "e.g. n_x)"
        )
    return True


def check_data(
    data: IOData,
    T_ini: int,  # noqa: N803
    N: int,  # noqa: N803
    n_x: int,
    *,
    rtol: float = DEFAULT_RANK_RTOL,
) -> None:
    """Run the length and persistency-of-excitation checks for DeePC (Assumption 5.1).

    Parameters
    ----------
    data : IOData
    T_ini, N, n_x : int
    rtol : float

    Raises
    ------
    DataLengthError, ExcitationError
    """
    check_length(data, T_ini, N, n_x)
    check_persistency_of_excitation(data, T_ini + N + n_x, rtol=rtol)


def select_rank(singular_values: ArrayLike, min_rank: int, min_gap: float = 10.0) -> int:
    """Rank at the largest singular-value gap at or after ``min_rank`` (low-rank denoising).

    Parameters
    ----------
    singular_values : array_like
        Descending singular values.
    min_rank : int
        Smallest admissible rank (``n_u (T_ini + N)`` for a behavioural model).
    min_gap : float
        The gap ratio ``s[r-1] / s[r]`` must exceed this, else the full length is returned.

    Returns
    -------
    int
    """
    min_rank = check_int("min_rank", min_rank, 1)
    s = np.asarray(singular_values, dtype=np.float64)
    n = s.size
    if n <= min_rank + 1:
        return n
    tiny = max(s[0], 1.0) * 1e-300
    ratios = s[min_rank - 1 : n - 1] / np.maximum(s[min_rank:], tiny)
    j = int(np.argmax(ratios))
    return min_rank + j if ratios[j] >= min_gap else n
