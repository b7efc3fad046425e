"""Collect persistently exciting input-output data from a Gymnasium environment.

:func:`collect_data` runs any environment with the Gymnasium ``reset``/``step`` API whose ``info``
carries the measured output as ``info["output"]`` (override with ``output_fn``) and whose
``env.unwrapped.input_set`` is the input polytope ``U = {u : A u <= b}`` (any object with ``.A`` and
``.b``; the finite bounds of ``env.action_space`` are intersected with it).

Excitation signals (all inside ``U``):

* ``"uniform"`` -- i.i.d. uniform samples of ``U`` (as in the paper, Sec. 6.1), by rejection
  sampling from the bounding box of ``U``;
* ``"prbs"`` -- a pseudo-random binary sequence per channel (a fresh random sign drawn with
  probability ``1/prbs_hold`` per step, else held) scaled to the largest box ``c + [-a, a]``
  around the Chebyshev centre ``c`` of ``U`` that fits in ``U``;
* ``"multisine"`` -- a random-phase multisine per channel on disjoint frequency grids, scaled into
  the same box.

Closed-loop collection (e.g. a quadcopter that must be stabilised): with ``pre_controller(y) -> u``
the applied input is ``pre_controller(y_t) + dither * (e_t - c)`` with the excitation ``e_t``,
pulled radially towards ``c`` into ``U`` if it leaves it. The *applied* (clipped) input is recorded.

Termination: if the environment terminates or truncates before an episode has its ``T`` samples,
the trajectory so far is kept as one experiment, the environment is reset and the collection
continues as a *new experiment* (mosaic data, :attr:`IOData.starts`). The output observed after the
terminal step has no input paired with it and is dropped.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import linprog

from safe_deepc_gym._progress import ProgressBar
from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.data.excitation import check_int, min_data_length
from safe_deepc_gym.data.iodata import CollectionError, DataError, DataLengthError, IOData
from safe_deepc_gym.geometry import as_halfspaces, chebyshev_ball

__all__ = ["InputSampler", "collect_data", "excitation_signal"]

Signal = Literal["uniform", "prbs", "multisine"]
SIGNALS = ("uniform", "prbs", "multisine")


class InputSampler:
    """Excitation signals inside an input polytope ``U = {u : A u <= b}``.

    Parameters
    ----------
    A : array_like, shape (m, n_u)
    b : array_like, shape (m,)
        The (bounded, full-dimensional) input set.

    Attributes
    ----------
    center : ndarray (n_u,)
        Chebyshev centre ``c`` of ``U``.
    lower, upper : ndarray (n_u,)
        Bounding box of ``U``.
    half_width : ndarray (n_u,)
        Half-widths ``a`` of the largest box ``c + [-a, a]`` in ``U`` proportional to the bounding
        box (PRBS and multisine amplitudes).
    """

    def __init__(self, A: ArrayLike, b: ArrayLike) -> None:
        self.A = np.asarray(A, dtype=np.float64)
        self.b = np.asarray(b, dtype=np.float64).ravel()
        n = self.A.shape[1]
        ball = chebyshev_ball(self.A, self.b, row_norms=np.linalg.norm(self.A, axis=1),
                              nonnegative=True)
        if ball is None or ball[1] <= 1e-12:
            raise DataError(
                "the input set U is empty, unbounded or has no interior (Chebyshev radius "
                f"{None if ball is None else ball[1]}): excitation needs a full-dimensional U"
            )
        self.center = ball[0]
        lo, hi = np.empty(n), np.empty(n)
        for i in range(n):
            for sign, out in ((1.0, lo), (-1.0, hi)):
                c = np.zeros(n)
                c[i] = sign
                r = linprog(c, A_ub=self.A, b_ub=self.b, bounds=[(None, None)] * n,
                            method="highs")
                if r.status != 0:
                    raise DataError(f"the input set U is unbounded in direction {i}")
                out[i] = r.x[i]
        self.lower, self.upper = lo, hi
        a0 = np.maximum(hi - self.center, self.center - lo)
        slack = self.b - self.A @ self.center
        denom = np.abs(self.A) @ a0
        t = np.min(np.where(denom > 0, slack / np.where(denom > 0, denom, 1.0), np.inf))
        self.half_width = t * a0

    def contains(self, u: ArrayLike, tol: float = 1e-9) -> Any:
        """Whether ``u`` (shape (n_u,) or (k, n_u)) lies in ``U``."""
        x = np.asarray(u, dtype=np.float64)
        return np.all(x @ self.A.T <= self.b + tol, axis=-1)

    def pull_inside(self, u: ArrayLike) -> FloatArray:
        """Move ``u`` radially towards the centre until it lies in ``U`` (identity inside)."""
        x = np.asarray(u, dtype=np.float64)
        d = x - self.center
        ad = self.A @ d
        slack = self.b - self.A @ self.center
        pos = ad > 1e-15
        theta = min(1.0, float(np.min(slack[pos] / ad[pos]))) if np.any(pos) else 1.0
        return self.center + theta * (1.0 - 1e-12) * d

    def uniform(self, n_steps: int, rng: np.random.Generator) -> FloatArray:
        """``n_steps`` i.i.d. uniform samples of ``U`` (rejection from the bounding box)."""
        n = self.A.shape[1]
        out = np.empty((0, n))
        tries = 0
        while out.shape[0] < n_steps:
            batch = rng.uniform(self.lower, self.upper, size=(max(2 * n_steps, 64), n))
            out = np.vstack([out, batch[self.contains(batch, 0.0)]])
            tries += 1
            if tries > 1000:
                raise DataError("rejection sampling of U accepts almost nothing (U is thin inside "
                                "its bounding box): use signal='prbs' or 'multisine'")
        return out[:n_steps]

    def prbs(self, n_steps: int, rng: np.random.Generator, hold: float = 1.0) -> FloatArray:
        """PRBS in the box ``c + [-a, a]`` (a fresh random sign with probability ``1/hold``)."""
        n = self.A.shape[1]
        if hold < 1.0:
            raise DataError(f"prbs_hold must be >= 1 (mean steps between redraws), got {hold}")
        s = rng.choice([-1.0, 1.0], size=(n_steps, n))
        redraw = rng.random((n_steps, n)) < 1.0 / hold
        for k in range(1, n_steps):
            s[k] = np.where(redraw[k], s[k], s[k - 1])
        return self.center + s * self.half_width

    def multisine(self, n_steps: int, rng: np.random.Generator) -> FloatArray:
        """Random-phase multisine per channel on disjoint frequency grids, in ``c + [-a, a]``."""
        n = self.A.shape[1]
        k_all = np.arange(1, max(n_steps // 2, n) + 1)
        t = np.arange(n_steps)
        s = np.zeros((n_steps, n))
        for j in range(n):
            ks = k_all[j::n]
            ph = rng.uniform(0, 2 * np.pi, size=ks.size)
            s[:, j] = np.cos(2 * np.pi * np.outer(t, ks) / max(n_steps, 2) + ph).sum(axis=1)
            peak = np.max(np.abs(s[:, j]))
            s[:, j] /= peak if peak > 0 else 1.0
        return self.center + s * self.half_width


def excitation_signal(
    input_set: Any,
    n_steps: int,
    signal: Signal = "uniform",
    *,
    seed: int | np.random.Generator | None = None,
    prbs_hold: float = 1.0,
) -> FloatArray:
    """Generate an excitation input sequence inside ``input_set`` without an environment.

    Parameters
    ----------
    input_set : polytope-like (.A, .b)
    n_steps : int
    signal : {"uniform", "prbs", "multisine"}
    seed : int or Generator, optional
    prbs_hold : float
        Mean number of steps between PRBS switches.

    Returns
    -------
    ndarray, shape (n_steps, n_u)
    """
    n_steps = check_int("n_steps", n_steps, 1)
    A, b = as_halfspaces(input_set, "input set", error=DataError, allow_tuple=False)
    sampler = InputSampler(A, b)
    rng = np.random.default_rng(seed)
    return _signal(sampler, n_steps, signal, rng, prbs_hold)


def _signal(sampler: InputSampler, n: int, signal: str, rng: np.random.Generator,
            hold: float) -> FloatArray:
    if signal == "uniform":
        return sampler.uniform(n, rng)
    if signal == "prbs":
        return sampler.prbs(n, rng, hold)
    if signal == "multisine":
        return sampler.multisine(n, rng)
    raise DataError(f"signal must be 'uniform', 'prbs' or 'multisine', got {signal!r}")


def _env_input_polytope(env: Any, input_set: Any = None) -> tuple[FloatArray, FloatArray]:
    base = getattr(env, "unwrapped", env)
    space = getattr(env, "action_space", None)
    rows_A, rows_b = [], []
    if input_set is None:
        input_set = getattr(base, "input_set", None)
    if input_set is not None:
        A, b = as_halfspaces(input_set, "input set", error=DataError, allow_tuple=False)
        rows_A.append(A)
        rows_b.append(b)
    if space is not None and hasattr(space, "low") and hasattr(space, "high"):
        lo = np.asarray(space.low, dtype=np.float64).ravel()
        hi = np.asarray(space.high, dtype=np.float64).ravel()
        n = lo.size
        eye = np.eye(n)
        for sign, bound in ((1.0, hi), (-1.0, -lo)):
            fin = np.isfinite(bound)
            if np.any(fin):
                rows_A.append(sign * eye[fin])
                rows_b.append(bound[fin])
    if not rows_A:
        raise DataError(
            "the environment has neither env.unwrapped.input_set nor a bounded Box action_space: "
            "pass input_set=Polytope(...)"
        )
    return np.vstack(rows_A), np.concatenate(rows_b)


def _default_output(obs: Any, info: dict[str, Any]) -> FloatArray:
    if "output" not in info:
        raise DataError(
            "the environment's info has no 'output' entry: pass output_fn=lambda obs, info: ..."
        )
    return np.asarray(info["output"], dtype=np.float64).ravel()


def collect_data(
    env: Any,
    T: int,  # noqa: N803
    *,
    signal: Signal = "uniform",
    seed: int | None = None,
    pre_controller: Callable[[FloatArray], ArrayLike] | None = None,
    dither: float = 1.0,
    episodes: int = 1,
    prbs_hold: float = 1.0,
    input_set: Any | None = None,
    output_fn: Callable[[Any, dict[str, Any]], ArrayLike] | None = None,
    reset_options: dict[str, Any] | None = None,
    max_restarts: int = 100,
    dt: float | None = None,
    progress: bool = False,
) -> IOData:
    """Run ``env`` with persistently exciting inputs in ``U`` and record ``(u_t, y_t)``.

    Parameters
    ----------
    env : gymnasium.Env-like
        ``reset(seed=..., options=...) -> (obs, info)``, ``step(u) -> (obs, r, term, trunc,
        info)`` with ``info["output"]``; ``env.unwrapped.input_set`` (``.A``, ``.b``) and/or a
        bounded Box ``action_space`` give ``U``.
    T : int
        Samples per episode: an integer >= ``min_data_length(n_u) = 3 (n_u + 1) - 1``, the
        length condition of Sec. 5.1 with ``T_ini = N = n_x = 1`` (8 for two inputs).
    signal : {"uniform", "prbs", "multisine"}
        Excitation (see the module docstring).
    seed : int, optional
        Seeds the excitation and the first ``env.reset``.
    pre_controller : callable ``y -> u``, optional
        Stabilising feedback (closed-loop data); the excitation is added as dither.
    dither : float
        Scale of the excitation around ``c`` added to ``pre_controller`` (ignored without it).
    episodes : int
        Number of episodes of ``T`` samples (each a separate experiment).
    prbs_hold : float
        Mean steps between PRBS switches.
    input_set : polytope-like, optional
        Overrides ``env.unwrapped.input_set`` (the action-space bounds still apply).
    output_fn : callable ``(obs, info) -> y``, optional
        Reads the output; default ``info["output"]``.
    reset_options : dict, optional
        Passed to ``env.reset``.
    max_restarts : int
        Maximum number of resets after terminations (guards against an env that always fails).
    dt : float, optional
        Sampling period; default ``env.unwrapped.dt`` if present, else ``nan``.
    progress : bool
        Show a progress bar of the samples (tqdm, on stderr), for long collections.

    Returns
    -------
    IOData
        ``u`` (T_total, n_u), ``y`` (T_total, n_y) float64 with one experiment per episode and an
        extra experiment after each termination (``starts``); ``metadata`` records the signal,
        seed, env id, number of terminations and ``output_indices`` of the environment if any.

    Raises
    ------
    DataError
        For invalid arguments (non-integer lengths included), a missing output, or too many
        terminations; :class:`DataLengthError` for ``T < min_data_length(n_u)``.
    """
    T = check_int("T", T, 1, "pass the number of samples per episode as an int, e.g. T=200")
    episodes = check_int("episodes", episodes, 1)
    max_restarts = check_int("max_restarts", max_restarts, 0)
    seed = None if seed is None else check_int("seed", seed, 0, "pass an int >= 0 or None")
    if signal not in SIGNALS:
        raise DataError(f"signal must be one of {list(SIGNALS)}, got {signal!r}")
    if not isinstance(dither, numbers.Real) or not np.isfinite(dither) or dither < 0:
        raise DataError(f"dither must be a finite non-negative float, got {dither!r}")
    A, b = _env_input_polytope(env, input_set)
    if T < min_data_length(A.shape[1]):
        raise DataLengthError(
            f"T={T} samples per episode are too few for any DeePC predictor: with n_u="
            f"{A.shape[1]} inputs the length condition (n_u+1)(T_ini+N+n_x)-1 needs at least "
            f"{min_data_length(A.shape[1])} (T_ini = N = n_x = 1); collect T >= "
            f"required_length(n_u, T_ini, N, n_x) samples, e.g. T=200"
        )
    f32 = _wants_f32(env)
    sampler = InputSampler(A, b)
    rng = np.random.default_rng(seed)
    read = output_fn if output_fn is not None else _default_output
    base = getattr(env, "unwrapped", env)
    if dt is None:
        dt = float(getattr(base, "dt", float("nan")))

    us: list[FloatArray] = []
    ys: list[FloatArray] = []
    starts: list[int] = []
    total = 0
    terminations = 0
    first_reset = True

    def do_reset() -> FloatArray:
        nonlocal first_reset
        kw: dict[str, Any] = {"options": reset_options} if reset_options is not None else {}
        if first_reset and seed is not None:
            kw["seed"] = int(seed)
        first_reset = False
        obs, info = env.reset(**kw)
        return np.asarray(read(obs, info), dtype=np.float64).ravel()

    bar = ProgressBar(T * episodes, "collecting data", enabled=progress, unit="sample")
    for _ep in range(episodes):
        y = do_reset()
        n_done = 0
        seg_u: list[FloatArray] = []
        seg_y: list[FloatArray] = []
        exc = _signal(sampler, T, signal, rng, prbs_hold)
        while n_done < T:
            e = exc[n_done]
            if pre_controller is not None:
                u = np.asarray(pre_controller(y), dtype=np.float64).ravel()
                u = u + dither * (e - sampler.center)
            else:
                u = e
            u = sampler.pull_inside(u)
            act = u.astype(np.float32) if f32 else u
            seg_u.append(np.asarray(act, dtype=np.float64))  # record what is applied
            seg_y.append(y)
            n_done += 1
            obs, _r, term, trunc, info = env.step(act)
            bar.update()
            y = np.asarray(read(obs, info), dtype=np.float64).ravel()
            if (term or trunc) and n_done < T:
                terminations += int(bool(term))
                starts.append(total)
                us.append(np.array(seg_u))
                ys.append(np.array(seg_y))
                total += len(seg_u)
                seg_u, seg_y = [], []
                if len(starts) > max_restarts + episodes:
                    raise CollectionError(
                        f"the environment ended {len(starts)} times during collection (more than "
                        f"max_restarts={max_restarts}): use a stabilising pre_controller, a smaller"
                        " excitation (dither) or a shorter T"
                    )
                y = do_reset()
        if seg_u:
            starts.append(total)
            us.append(np.array(seg_u))
            ys.append(np.array(seg_y))
            total += len(seg_u)
    bar.close()

    spec = getattr(env, "spec", None)
    meta: dict[str, Any] = {
        "signal": signal,
        "seed": seed,
        "env_id": getattr(spec, "id", None),
        "episodes": episodes,
        "samples_per_episode": T,
        "terminations": terminations,
        "closed_loop": pre_controller is not None,
        "dither": float(dither) if pre_controller is not None else None,
        "prbs_hold": float(prbs_hold) if signal == "prbs" else None,
    }
    oi = getattr(base, "output_indices", None)
    if oi is not None:
        meta["output_indices"] = [int(i) for i in np.asarray(oi).ravel()]
    return IOData(np.concatenate(us), np.concatenate(ys), dt, tuple(starts), meta)


def _wants_f32(env: Any) -> bool:
    space = getattr(env, "action_space", None)
    return getattr(space, "dtype", None) == np.float32
