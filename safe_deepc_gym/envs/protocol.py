"""The environment protocol: what a Gymnasium env exposes for the DeePC policy and the shield.

The policy and the safety filter need six pieces of an env (docs/env_protocol.md has the table
and a tutorial env):

| piece             | attribute (``env.unwrapped`` or a wrapper)   | adapter keyword          |
| ----------------- | -------------------------------------------- | ------------------------ |
| scene             | ``scene`` (a Scene or a scene name)          | ``scene=``               |
| true input set U  | ``input_set`` (a Polytope)                   | ``input_set=``           |
| position outputs  | ``output_indices`` (ints)                    | ``output_indices=``      |
| stop input        | ``equilibrium_input`` (in U)                 | ``equilibrium_input=``   |
| measured output   | ``output_fn``, else ``info["output"]``/obs   | ``output_fn=``           |
| output length     | ``output_dim``                               | ``n_y=``                 |
| footprint (opt.)  | ``footprint`` (default: a point)             | ``footprint=``           |

:func:`env_interface` reads them (a keyword overrides the attribute), checks all of them and
raises one :class:`EnvProtocolError` naming every missing or invalid piece and how to provide
it. When ``n_y`` is declared neither way, it is measured from the output of one ``env.reset()``.
The policy and the shield plan in :func:`planning_scene`: the scene grown by the footprint.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from safe_deepc_gym._typing import FloatArray
from safe_deepc_gym.envs.footprint import Footprint, as_footprint, footprint_scene
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, resolve_scene

__all__ = ["EnvInterface", "EnvProtocolError", "OutputFn", "env_interface", "planning_scene"]

#: Reads the measured output from ``(obs, info)``.
OutputFn = Callable[[Any, Mapping[str, Any]], ArrayLike]
_MISSING: Any = object()
_TOL = 1e-9  # membership tolerance of the equilibrium input in U
#: piece -> how to provide it (named in the errors)
_HOW = {
    "scene": "set env.unwrapped.scene = Scene(...) (or a scene name) or pass scene=...",
    "input_set": "set env.unwrapped.input_set = Polytope(A, b), the true input set U, or pass "
                 "input_set=...",
    "output_indices": "set env.unwrapped.output_indices = (i_x, i_y, ...), the output entries "
                      "holding the position, or pass output_indices=...",
    "equilibrium_input": "set env.unwrapped.equilibrium_input (the 'stop' input: zeros for a "
                         "velocity-commanded robot, the hover thrust for a multirotor) or pass "
                         "equilibrium_input=...",
    "output_fn": "pass output_fn=lambda obs, info: ... (or set env.unwrapped.output_fn)",
    "n_y": "set env.unwrapped.output_dim or pass n_y=...",
}


class EnvProtocolError(ValueError):
    """An env lacks pieces of the protocol or has invalid ones; ``problems`` lists each one."""

    def __init__(self, problems: list[str] | tuple[str, ...], env_name: str = "the env") -> None:
        self.problems = tuple(problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(
            f"{env_name} does not meet the environment protocol of safe_deepc_gym "
            f"(docs/env_protocol.md); {len(self.problems)} problem(s):\n{lines}"
        )


def _is_int(v: Any) -> bool:
    return isinstance(v, numbers.Integral | np.integer) and not isinstance(v, bool | np.bool_)


def _check_pieces(p: dict[str, Any], problems: list[str]) -> dict[str, Any]:
    """Validate and normalise the pieces in ``p`` (missing ones are ``_MISSING``)."""
    out: dict[str, Any] = {}
    scene = p["scene"]
    if scene is not _MISSING:
        try:
            out["scene"] = resolve_scene(scene)
        except ValueError as e:
            problems.append(f"scene: {e}; {_HOW['scene']}")
    U = p["input_set"]  # noqa: N806
    if U is not _MISSING:
        if not isinstance(U, Polytope):
            problems.append(f"input_set: a {type(U).__name__} ({U!r}), not a Polytope; "
                            f"{_HOW['input_set']}")
        elif U.chebyshev_center()[1] <= 1e-12:
            problems.append(f"input_set: {U!r} has no interior (Chebyshev radius "
                            f"{U.chebyshev_center()[1]:.3g}); pass a full-dimensional U")
        else:
            out["input_set"] = U
    n_y = p["n_y"]
    if n_y is not _MISSING:
        if _is_int(n_y) and int(n_y) >= 1:
            out["n_y"] = int(n_y)
        else:
            problems.append(f"n_y: must be an integer >= 1, got {n_y!r}; {_HOW['n_y']}")
    oi = p["output_indices"]
    if oi is not _MISSING:
        vals = list(np.ravel(np.asarray(oi, dtype=object))) if np.ndim(oi) <= 1 else None
        if not vals or not all(_is_int(i) for i in vals):
            problems.append(f"output_indices: must be a non-empty sequence of integers, got "
                            f"{oi!r}; {_HOW['output_indices']}")
        else:
            idx = tuple(int(i) for i in vals)
            bad = [i for i in idx if i < 0 or ("n_y" in out and i >= out["n_y"])]
            if bad or len(set(idx)) != len(idx):
                problems.append(
                    f"output_indices: {idx} must be distinct and in range(n_y) with n_y = "
                    f"{out.get('n_y', '?')} (bad: {bad or 'repeated'}); {_HOW['output_indices']}")
            elif "scene" in out and len(idx) != out["scene"].dim:
                problems.append(
                    f"output_indices: {idx} names {len(idx)} position entries but the scene "
                    f"{out['scene'].name!r} is {out['scene'].dim}-D; name one output per "
                    "scene coordinate")
            else:
                out["output_indices"] = idx
    eq = p["equilibrium_input"]
    if eq is not _MISSING:
        try:
            u = np.array(eq, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            u = None
        n_u = out["input_set"].dim if "input_set" in out else None
        if u is None or not np.all(np.isfinite(u)) or (n_u is not None and u.shape != (n_u,)):
            problems.append(f"equilibrium_input: must be {n_u or 'n_u'} finite numbers, got "
                            f"{eq!r}; {_HOW['equilibrium_input']}")
        elif n_u is not None and not out["input_set"].contains(u, _TOL):
            problems.append(f"equilibrium_input: {u.tolist()} is not in U = {out['input_set']!r};"
                            f" pass the input that holds the robot at rest, inside U")
        else:
            u.setflags(write=False)
            out["equilibrium_input"] = u
    fn = p["output_fn"]
    if fn is not None and fn is not _MISSING and not callable(fn):
        problems.append(f"output_fn: {fn!r} is not callable; {_HOW['output_fn']}")
    out["output_fn"] = fn if callable(fn) else None
    return out


@dataclass(frozen=True, eq=False)
class EnvInterface:
    """The protocol pieces of one env, checked (build it with :func:`env_interface`).

    Attributes
    ----------
    scene : Scene
        Workspace, obstacles, start, target and ``d_min`` (the safety requirement).
    input_set : Polytope
        The true input set ``U`` (full-dimensional, bounded).
    output_indices : tuple of int
        Entries of the output ``y`` holding the position (the scene's coordinates).
    equilibrium_input : ndarray, shape (n_u,)
        The "stop" input, in ``U`` (read-only).
    n_y : int
        Length of the measured output.
    output_fn : callable ``(obs, info) -> y`` or None
        How :meth:`output` reads ``y``; None: ``info["output"]``, else the flat observation.
    footprint : Footprint
        The robot's body (default the paper's point); :attr:`planning_scene` is grown by it.

    Raises
    ------
    EnvProtocolError
        On construction, naming every invalid piece.
    """

    scene: Scene
    input_set: Polytope
    output_indices: tuple[int, ...]
    equilibrium_input: FloatArray
    n_y: int
    output_fn: OutputFn | None = field(default=None, repr=False)
    footprint: Footprint = field(default_factory=Footprint.point)
    _planning_scene: Scene = field(init=False, repr=False)

    def __post_init__(self) -> None:
        problems: list[str] = []
        out = _check_pieces({f: getattr(self, f) for f in (
            "scene", "input_set", "output_indices", "equilibrium_input", "n_y", "output_fn")},
            problems)
        if problems:
            raise EnvProtocolError(problems, "EnvInterface(...)")
        for k, v in out.items():
            object.__setattr__(self, k, v)
        fp = as_footprint(self.footprint, dim=self.scene.dim)  # raises with the fix
        object.__setattr__(self, "footprint", fp)
        object.__setattr__(self, "_planning_scene", footprint_scene(self.scene, fp))

    @property
    def planning_scene(self) -> Scene:
        """The scene grown by the footprint (:func:`~.footprint.footprint_scene`)."""
        return self._planning_scene

    @property
    def n_u(self) -> int:
        """Number of inputs."""
        return self.input_set.dim

    def output(self, obs: Any, info: Mapping[str, Any] | None = None) -> FloatArray:
        """The measured output ``y`` (float64, shape ``(n_y,)``) of a reset or step.

        ``output_fn(obs, info)`` if given, else ``info["output"]``, else the flat ``obs``.
        Non-finite entries are returned as they are (the policy and the shield flag them).

        Raises
        ------
        EnvProtocolError
            If the output is not ``n_y`` numbers.
        """
        info = {} if info is None else info
        if self.output_fn is not None:
            src, raw = "output_fn(obs, info)", self.output_fn(obs, info)
        elif isinstance(info, Mapping) and "output" in info:
            src, raw = "info['output']", info["output"]
        else:
            src, raw = "the observation (info has no 'output')", obs
        try:
            y = np.asarray(raw, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            y = None
        if y is None or y.shape != (self.n_y,):
            raise EnvProtocolError(
                [f"output: {src} gave {raw!r}, not {self.n_y} numbers (n_y = {self.n_y}); "
                 f"{_HOW['output_fn']}"])
        return y


def _lookup(env: Any, name: str, problems: list[str]) -> Any:
    """``name`` read through the wrappers of ``env`` down to ``env.unwrapped`` (or _MISSING)."""
    getter = getattr(env, "get_wrapper_attr", None)
    try:
        if callable(getter):
            return getter(name)
        return getattr(getattr(env, "unwrapped", env), name)
    except AttributeError:
        return _MISSING
    except Exception as e:  # noqa: BLE001 - a property of a user env may raise anything
        problems.append(f"{name}: reading the attribute raised {type(e).__name__}: {e}")
        return _MISSING


def _probe_n_y(env: Any, output_fn: OutputFn | None, problems: list[str]) -> Any:
    """``n_y`` measured from one ``env.reset()`` (the env declares it nowhere)."""
    try:
        obs, info = env.reset()
        raw = output_fn(obs, info) if output_fn is not None else (
            info["output"] if isinstance(info, Mapping) and "output" in info else obs)
        return int(np.asarray(raw, dtype=np.float64).size)
    except Exception as e:  # noqa: BLE001 - report, with the fix, in the one error
        problems.append(f"n_y: not declared, and measuring the output of env.reset() failed "
                        f"({type(e).__name__}: {e}); {_HOW['n_y']} or {_HOW['output_fn']}")
        return _MISSING


def env_interface(
    env: Any,
    *,
    scene: Scene | str | None = None,
    input_set: Polytope | None = None,
    output_indices: ArrayLike | None = None,
    equilibrium_input: ArrayLike | None = None,
    output_fn: OutputFn | None = None,
    n_y: int | None = None,
    footprint: Any = None,
) -> EnvInterface:
    """Read and check the protocol pieces of ``env``; keywords override its attributes.

    Parameters
    ----------
    env : gymnasium.Env
        The env, possibly wrapped; attributes are read with ``env.get_wrapper_attr`` (the
        outermost wrapper that has one, else ``env.unwrapped``).
    scene : Scene or str, optional
        Overrides ``scene``.
    input_set : Polytope, optional
        Overrides ``input_set`` (the true input set ``U``).
    output_indices : sequence of int, optional
        Overrides ``output_indices``.
    equilibrium_input : array_like, optional
        Overrides ``equilibrium_input`` (must lie in ``U``).
    output_fn : callable ``(obs, info) -> y``, optional
        Overrides ``output_fn``; without either the output is ``info["output"]``, else ``obs``.
    n_y : int, optional
        Overrides ``output_dim``; without either one ``env.reset()`` measures it.
    footprint : optional
        Overrides ``footprint`` (:func:`~.footprint.as_footprint`); default a point.

    Returns
    -------
    EnvInterface

    Raises
    ------
    EnvProtocolError
        (a ``ValueError``) naming every missing or invalid piece and how to provide it.
    """
    problems: list[str] = []
    given = {"scene": scene, "input_set": input_set, "output_indices": output_indices,
             "equilibrium_input": equilibrium_input, "output_fn": output_fn, "n_y": n_y}
    attr = {"n_y": "output_dim"}
    pieces = {k: v if v is not None else _lookup(env, attr.get(k, k), problems)
              for k, v in given.items()}
    if pieces["output_fn"] is _MISSING:
        pieces["output_fn"] = None
    for k in ("scene", "input_set", "output_indices", "equilibrium_input"):
        if pieces[k] is _MISSING:
            problems.append(f"{k}: missing; {_HOW[k]}")
    if pieces["n_y"] is _MISSING and not any(p.startswith("n_y") for p in problems):
        fn = pieces["output_fn"]
        pieces["n_y"] = _probe_n_y(env, fn if callable(fn) else None, problems)
    out = _check_pieces(pieces, problems)
    space = getattr(env, "action_space", None)
    shape = getattr(space, "shape", None)
    if "input_set" in out and shape is not None and int(np.prod(shape)) != out["input_set"].dim:
        problems.append(f"input_set: U is {out['input_set'].dim}-D but env.action_space has "
                        f"shape {shape}; {_HOW['input_set']}")
    if problems:
        raise EnvProtocolError(problems, f"env {type(getattr(env, 'unwrapped', env)).__name__}")
    fp = footprint if footprint is not None else _lookup(env, "footprint", problems)
    try:
        fp = as_footprint(None if fp is _MISSING else fp, dim=out["scene"].dim)
    except ValueError as e:
        raise EnvProtocolError([f"footprint: {e}"]) from None
    return EnvInterface(out["scene"], out["input_set"], out["output_indices"],
                        out["equilibrium_input"], out["n_y"], out["output_fn"], fp)


def planning_scene(env: Any) -> Scene:
    """The scene the policy and the shield plan and constrain in: the footprint's.

    ``env.unwrapped.footprint_scene`` when the env keeps one (the ``SafeDeePC-*`` envs), else
    ``scene`` grown by ``env.unwrapped.footprint`` (:func:`~.footprint.footprint_scene`), else
    ``scene`` (a point robot). The centre's clearance there is the footprint's in ``scene``.
    """
    base = getattr(env, "unwrapped", env)
    sc = getattr(base, "footprint_scene", None)
    if isinstance(sc, Scene):
        return sc
    scene = resolve_scene(base.scene)
    fp = getattr(base, "footprint", None)
    return scene if fp is None else footprint_scene(scene, as_footprint(fp, dim=scene.dim))
