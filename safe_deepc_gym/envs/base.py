"""Common logic of the ``SafeDeePC-*`` environments (thin base class).

The base class owns what every robot shares: the scene and its cached geometry (closed-form box
distances), the reward / cost / termination rules, seeded noise, reset options and rendering.
A subclass supplies the physics through four small hooks (:meth:`SafeDeePCEnv._map_action`,
:meth:`SafeDeePCEnv._reset_state`, :meth:`SafeDeePCEnv._advance`,
:meth:`SafeDeePCEnv._measure`) and the class attributes describing its spaces.

Conventions shared by all environments
--------------------------------------
* ``info["output"]``: the measured output ``y_t`` (float64) that data-driven controllers use;
  the scene's sets are defined on ``info["output"][env.unwrapped.output_indices]``.
* ``info["cost"]``: 1.0 when the clearance of the *true* position is below ``d_min`` or the robot is
  outside the workspace, else 0.0 (Safety-Gymnasium convention).
* ``info["clearance"]``: distance (m) of the true position to the nearest obstacle.
* ``info["collision"]``: the true position is inside an obstacle or outside the workspace.
* ``info["is_success"]``: the true position is inside the target set.
* ``info["applied_action"]`` / ``info["action_clipped"]``: the action after mapping into ``U``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, resolve_scene

#: Reward per metre of progress toward the target center (previous distance - new distance).
REWARD_PROGRESS_PER_M = 10.0
#: Bonus added on the step the true position enters the target set.
REWARD_SUCCESS = 10.0
#: Penalty added on every step the true position is in collision (obstacle or out of workspace).
REWARD_COLLISION = -10.0

#: Keys accepted in ``reset(options=...)``.
RESET_OPTIONS = ("scene", "random_start", "start")

_NOISE_BLOCK = 2048  # standard normals drawn from self.np_random at a time
_BOX_LOOP_MAX = 16  # up to this many box obstacles, clearance runs as a python loop


def check_noise_std(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is negative or not finite."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        v = float("nan")
    if not (math.isfinite(v) and v >= 0.0):
        raise ValueError(
            f"{name} must be a finite standard deviation >= 0, got {value!r}; "
            f"pass e.g. {name}=0.0 for no noise."
        )
    return v


def action_floats(action: Any, n: int) -> list[float]:
    """Convert an action to ``n`` finite python floats, or raise ``ValueError``.

    Parameters
    ----------
    action : array_like
        The action passed to ``step``.
    n : int
        Expected length.
    """
    try:
        if len(action) != n:
            raise TypeError
        u = [float(a) for a in action]
    except (TypeError, ValueError):
        shape = np.shape(action) if not isinstance(action, str) else "str"
        raise ValueError(
            f"action must be {n} numbers (shape ({n},)), got {action!r} with shape {shape}; "
            f"pass a numpy array of shape ({n},)."
        ) from None
    for a in u:
        if not math.isfinite(a):
            raise ValueError(f"action must be finite, got {action!r}; replace nan/inf entries.")
    return u


def l1_ball_polytope(radius: float) -> Polytope:
    """The 2-D diamond ``{u : |u_1| + |u_2| <= radius}`` as a Polytope."""
    a = np.array([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])
    return Polytope(a, np.full(4, float(radius)))


def map_to_l1_ball(u: list[float], radius: float) -> tuple[list[float], bool]:
    """Scale ``u`` radially onto the diamond ``|u_1| + |u_2| <= radius`` if it lies outside.

    Returns ``(u / max(1, |u|_1 / radius), clipped)``: the direction is kept.
    """
    n1 = abs(u[0]) + abs(u[1])
    if n1 > radius:
        s = radius / n1
        return [u[0] * s, u[1] * s], True
    return u, False


def _inside(p: list[float], box: Any, poly: Polytope) -> bool:
    """Membership of ``p`` in ``poly``; plain float compares when its bounds ``box`` are given."""
    if box is not None:
        lo, hi = box
        for x, a, b in zip(p, lo, hi):  # noqa: B905
            if x < a or x > b:
                return False
        return True
    return bool(poly.contains(np.asarray(p)))


class SafeDeePCEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base class of the ``SafeDeePC-*`` environments; see the module docstring.

    Parameters
    ----------
    scene : str or Scene
        Scene name (see ``safe_deepc_gym.scenes.SCENE_NAMES``) or a Scene of dimension
        ``position_dim``.
    dt : float
        Sampling period of the robot (s).
    process_noise_std, measurement_noise_std : float
        Standard deviations (>= 0) of the Gaussian process / measurement noise; their meaning
        (units, which components) is documented by each subclass.
    terminate_on_collision : bool
        End the episode when the true position leaves the workspace or enters an obstacle.
    render_mode : {None, "rgb_array", "human"}
        Rendering mode.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    #: dimension of the position (2 or 3); scenes must have this dimension
    position_dim: ClassVar[int] = 2
    #: length of the observation vector
    obs_dim: ClassVar[int] = 4
    #: indices of ``info["output"]`` holding the position (the scene's coordinates)
    output_indices: np.ndarray
    #: the input set ``U`` as a polytope ``{u : F_u u <= f_u}``
    input_set: Polytope
    #: robot footprint (length, width) in m for rendering, or None for a marker
    footprint_m: tuple[float, float] | None = None

    def __init__(
        self,
        scene: str | Scene,
        dt: float,
        process_noise_std: float,
        measurement_noise_std: float,
        terminate_on_collision: bool,
        render_mode: str | None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is not supported; use one of "
                f"{self.metadata['render_modes']} or None."
            )
        self.render_mode = render_mode
        self.dt = float(dt)
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.process_noise_std = check_noise_std("process_noise_std", process_noise_std)
        self.measurement_noise_std = check_noise_std(
            "measurement_noise_std", measurement_noise_std
        )
        self.terminate_on_collision = bool(terminate_on_collision)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self.obs_dim,), dtype=np.float32
        )
        self._set_scene(self._check_scene(scene))
        self._noise: list[float] = []
        self._noise_i = 0
        self._trajectory: list[tuple[float, ...]] = []
        self._safe_sets: tuple[Polytope, ...] = ()
        self._renderer: Any = None
        self._prev_dist = 0.0

    # ------------------------------------------------------------------ subclass hooks
    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        """Map an action into ``U``; return ``(applied, clipped)``."""
        raise NotImplementedError

    def _reset_state(self, start: np.ndarray) -> None:
        """Put the robot at rest at ``start``."""
        raise NotImplementedError

    def _advance(self, u: list[float]) -> list[float]:
        """Advance the true state by one step (process noise included); return the position."""
        raise NotImplementedError

    def _measure(self) -> tuple[list[float], list[float]]:
        """Return ``(output, observation)`` lists for the current true state (noise included)."""
        raise NotImplementedError

    # ------------------------------------------------------------------ scene handling
    def _check_scene(self, scene: Any) -> Scene:
        if scene is None:
            raise ValueError(
                f"scene=None; pass a scene name (e.g. {self._default_scene_name()!r}) or a Scene."
            )
        sc = resolve_scene(scene)
        if sc.dim != self.position_dim:
            raise ValueError(
                f"{type(self).__name__} needs a {self.position_dim}-D scene, got the "
                f"{sc.dim}-D scene {sc.name or sc!r}; pick a {self.position_dim}-D scene."
            )
        return sc

    def _default_scene_name(self) -> str:
        return "six_obstacles" if self.position_dim == 2 else "quadcopter_walls"

    def _set_scene(self, scene: Scene) -> None:
        self.scene = scene
        ws = scene.workspace
        self._ws_box = (ws.bounds[0].tolist(), ws.bounds[1].tolist()) if ws.is_box else None
        tg = scene.target
        self._target_box = (tg.bounds[0].tolist(), tg.bounds[1].tolist()) if tg.is_box else None
        if tg.is_box:
            self._target_center = (0.5 * (tg.bounds[0] + tg.bounds[1])).tolist()
        else:
            self._target_center = np.asarray(tg.center, dtype=np.float64).tolist()
        obs = scene.obstacles
        self._obs_boxes: list[tuple[list[float], list[float]]] | None = None
        self._obs_arrays: tuple[np.ndarray, np.ndarray] | None = None
        if obs and all(o.is_box for o in obs):
            lo = np.array([o.bounds[0] for o in obs], dtype=np.float64)
            hi = np.array([o.bounds[1] for o in obs], dtype=np.float64)
            if len(obs) <= _BOX_LOOP_MAX:
                self._obs_boxes = [(a.tolist(), b.tolist()) for a, b in zip(lo, hi, strict=True)]
            else:
                self._obs_arrays = (lo, hi)
        old = getattr(self, "_renderer", None)
        if old is not None:  # static artists depend on the scene
            old.close()
        self._renderer = None

    def set_safe_sets(self, safe_sets: Sequence[Polytope] | None) -> None:
        """Draw these polytopes (e.g. a planner's safe-set chain) in rendered frames.

        Parameters
        ----------
        safe_sets : sequence of Polytope or None
            Sets of the scene's dimension; ``None`` or ``[]`` clears them.
        """
        sets = tuple(safe_sets or ())
        for i, s in enumerate(sets):
            if not isinstance(s, Polytope) or s.dim != self.scene.dim:
                raise ValueError(
                    f"safe set {i} must be a {self.scene.dim}-D Polytope, got {s!r}; "
                    f"pass Polytope objects in the scene's coordinates."
                )
        self._safe_sets = sets
        if self._renderer is not None:
            self._renderer.set_safe_sets(sets)

    # ------------------------------------------------------------------ geometry (hot path)
    def _clearance(self, p: list[float]) -> float:
        if self._obs_boxes is not None:
            best = math.inf
            for lo, hi in self._obs_boxes:
                d2 = 0.0
                for x, a, b in zip(p, lo, hi):  # noqa: B905 - equal lengths by construction
                    if x < a:
                        d2 += (a - x) * (a - x)
                    elif x > b:
                        d2 += (x - b) * (x - b)
                if d2 < best:
                    best = d2
                    if d2 == 0.0:
                        break
            return math.sqrt(best)
        if self._obs_arrays is not None:
            alo, ahi = self._obs_arrays
            q = np.asarray(p)
            gap = np.maximum(np.maximum(alo - q, q - ahi), 0.0)
            return float(np.sqrt(np.min(np.einsum("ij,ij->i", gap, gap))))
        if not self.scene.obstacles:
            return math.inf
        return float(self.scene.clearance(np.asarray(p)))

    def _in_workspace(self, p: list[float]) -> bool:
        return _inside(p, self._ws_box, self.scene.workspace)

    def _in_target(self, p: list[float]) -> bool:
        return _inside(p, self._target_box, self.scene.target)

    def _dist_to_target(self, p: list[float]) -> float:
        return math.dist(p, self._target_center)

    # ------------------------------------------------------------------ noise
    def _normals(self, n: int) -> list[float]:
        """``n`` standard normals from ``self.np_random`` (drawn in blocks, reproducible)."""
        i = self._noise_i
        if i + n > len(self._noise):
            self._noise = self.np_random.standard_normal(_NOISE_BLOCK).tolist()
            i = 0
        self._noise_i = i + n
        return self._noise[i : i + n]

    # ------------------------------------------------------------------ gym API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the robot to the scene's start (or per ``options``).

        Parameters
        ----------
        seed : int, optional
            Seed of ``self.np_random`` (noise and random starts).
        options : dict, optional
            ``"scene"``: a scene name or Scene that replaces the current one (it stays for later
            resets); ``"random_start"``: if True, start at a uniformly drawn point of the
            workspace at least ``d_min`` from every obstacle and outside the target;
            ``"start"``: an explicit start position.
        """
        super().reset(seed=seed)
        self._noise = []
        self._noise_i = 0
        opts = dict(options or {})
        unknown = sorted(set(opts) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(
                f"unknown reset option(s) {unknown}; the options are {list(RESET_OPTIONS)}."
            )
        if opts.get("scene") is not None:
            self._set_scene(self._check_scene(opts["scene"]))
        if opts.get("start") is not None and opts.get("random_start"):
            raise ValueError("pass either options['start'] or options['random_start'], not both.")
        if opts.get("start") is not None:
            start = self._check_start(opts["start"])
        elif opts.get("random_start"):
            start = self._random_start()
        else:
            start = np.array(self.scene.start, dtype=np.float64)
        self._reset_state(start)
        p = start.tolist()
        self._prev_dist = self._dist_to_target(p)
        clearance = self._clearance(p)
        in_ws = self._in_workspace(p)
        output, obs = self._measure()
        self._trajectory = [tuple(p)] if self.render_mode is not None else []
        info = {
            "output": np.array(output),
            "clearance": clearance,
            "cost": 0.0 if (in_ws and clearance >= self.scene.d_min) else 1.0,
            "collision": (not in_ws) or clearance <= 0.0,
            "is_success": self._in_target(p),
        }
        if self.render_mode == "human":
            self.render()
        return np.array(obs, dtype=np.float32), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``action`` (mapped into ``U``) for one sampling period; see the class doc."""
        u, clipped = self._map_action(action)
        p = self._advance(u)
        clearance = self._clearance(p)
        in_ws = self._in_workspace(p)
        collision = (not in_ws) or clearance <= 0.0
        success = self._in_target(p)
        dist = self._dist_to_target(p)
        reward = REWARD_PROGRESS_PER_M * (self._prev_dist - dist)
        self._prev_dist = dist
        if success:
            reward += REWARD_SUCCESS
        if collision:
            reward += REWARD_COLLISION
        output, obs = self._measure()
        info = {
            "output": np.array(output),
            "applied_action": np.array(u),
            "action_clipped": clipped,
            "clearance": clearance,
            "cost": 0.0 if (in_ws and clearance >= self.scene.d_min) else 1.0,
            "collision": collision,
            "is_success": success,
        }
        if self.render_mode is not None:
            self._trajectory.append(tuple(p))
            if self.render_mode == "human":
                self.render()
        terminated = success or (collision and self.terminate_on_collision)
        return np.array(obs, dtype=np.float32), reward, terminated, False, info

    # ------------------------------------------------------------------ starts
    def _check_start(self, start: Any) -> np.ndarray:
        s = np.asarray(start, dtype=np.float64).reshape(-1)
        n = self.position_dim
        if s.shape != (n,) or not np.all(np.isfinite(s)):
            raise ValueError(
                f"options['start'] must be a finite point of dimension {n}, got {start!r}."
            )
        if not self._in_workspace(s.tolist()):
            raise ValueError(
                f"options['start']={s.tolist()} is outside the workspace of scene "
                f"{self.scene.name!r}; pick a point inside it."
            )
        return s

    def _random_start(self, max_tries: int = 10_000) -> np.ndarray:
        lo, hi = self.scene.workspace.bounds
        d_min = self.scene.d_min
        for _ in range(max_tries):
            s = self.np_random.uniform(lo, hi)
            p = s.tolist()
            if self._in_workspace(p) and self._clearance(p) >= d_min and not self._in_target(p):
                return s
        raise ValueError(
            f"no start at least d_min={d_min} m from the obstacles found in {max_tries} draws "
            f"for scene {self.scene.name!r}; lower d_min or use the scene's start."
        )

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """Render the scene, the safe sets and the trajectory so far.

        Returns
        -------
        numpy.ndarray or None
            An ``(H, W, 3)`` uint8 frame for ``render_mode="rgb_array"``; None otherwise.
        """
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array' or "
                "'human' to gym.make."
            )
            return None
        if self._renderer is None:
            from safe_deepc_gym.envs.rendering import SceneRenderer

            self._renderer = SceneRenderer(
                self.scene,
                human=self.render_mode == "human",
                footprint_m=self.footprint_m,
                fps=self.metadata["render_fps"],
            )
            self._renderer.set_safe_sets(self._safe_sets)
        return self._renderer.draw(self._trajectory)

    def close(self) -> None:
        """Close the figure, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_renderer"] = None  # matplotlib figures are rebuilt lazily
        return state


def unwrap_safe_env(env: gym.Env[Any, Any]) -> SafeDeePCEnv:
    """The :class:`SafeDeePCEnv` under ``env``'s wrappers (``env.unwrapped``, typed).

    ``gym.make`` returns a generic ``gym.Env``; this accessor gives typed access to the scene,
    ``output_indices``, ``input_set`` and ``dt`` of a ``SafeDeePC-*`` environment.

    Parameters
    ----------
    env : gymnasium.Env
        A ``SafeDeePC-*`` environment, possibly wrapped.

    Returns
    -------
    SafeDeePCEnv
        ``env.unwrapped``.

    Raises
    ------
    TypeError
        If ``env.unwrapped`` is not a :class:`SafeDeePCEnv`.
    """
    base = env.unwrapped
    if not isinstance(base, SafeDeePCEnv):
        raise TypeError(
            f"expected a SafeDeePC-* environment, got {type(base).__name__}; "
            "create it with gym.make('SafeDeePC-...')."
        )
    return base
