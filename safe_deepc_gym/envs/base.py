"""The base class of the ``SafeDeePC-*`` environments: the Gymnasium protocol, written once.

The base class owns what every robot shares: the scene (its sets cached as floats,
:class:`~safe_deepc_gym.envs.scene_cache.SceneCache`), the reward / cost / termination rules,
seeded noise, reset options, the observation layout and rendering. A subclass names its robot
(a :class:`~safe_deepc_gym.dynamics.RobotModel`), its spaces and its input set ``U``, and maps
an action into ``U`` (:meth:`SafeDeePCEnv._map_action`).

The robot's true state ``x_t`` (a float list) is stepped by the model; process noise is added to
the state entries ``process_noise_indices``. The output ``y_t`` is the first ``output_dim``
state entries plus measurement noise; its first ``position_dim`` entries are the measured
position (``output_indices``), the coordinates of the scene's sets.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np

from safe_deepc_gym.dynamics import RobotModel
from safe_deepc_gym.envs.actions import (  # re-exported: their home until now
    action_floats,
    check_noise_std,
    l1_ball_polytope,
    map_to_l1_ball,
)
from safe_deepc_gym.envs.footprint import Footprint, as_footprint, footprint_cache, footprint_scene
from safe_deepc_gym.envs.moving_obstacles import MovingObstacles
from safe_deepc_gym.envs.observation import ObservationBox, position_box
from safe_deepc_gym.envs.obstacle_events import ObstacleEvents
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, resolve_scene

__all__ = ["REWARD_COLLISION", "REWARD_PROGRESS_PER_M", "REWARD_SUCCESS", "RESET_OPTIONS",
           "SafeDeePCEnv", "action_floats", "check_noise_std", "l1_ball_polytope",
           "map_to_l1_ball", "unwrap_safe_env"]

#: Reward per metre of progress toward the target center (previous distance - new distance).
REWARD_PROGRESS_PER_M = 10.0
#: Bonus added on the step the true position enters the target set.
REWARD_SUCCESS = 10.0
#: Penalty added on every step the true position is in collision (obstacle or out of workspace).
REWARD_COLLISION = -10.0

#: Keys accepted in ``reset(options=...)``.
RESET_OPTIONS = ("scene", "random_start", "start")

_NOISE_BLOCK = 2048  # standard normals drawn from self.np_random at a time


class SafeDeePCEnv(gym.Env[np.ndarray, np.ndarray]):
    """Base class of the ``SafeDeePC-*`` environments; see the module docstring.

    ## Rewards

    | Term                                                | Reward    | Constant                |
    | --------------------------------------------------- | --------- | ----------------------- |
    | progress to the target centre (true position)       | 10 per m  | `REWARD_PROGRESS_PER_M` |
    | entering the target set                             | +10       | `REWARD_SUCCESS`        |
    | every step in collision                             | -10       | `REWARD_COLLISION`      |

    Observations are clipped to finite bounds (``envs.observation``), ``info["output"]`` is not.

    ## Info

    | Key                | Value                                                            |
    | ------------------ | ---------------------------------------------------------------- |
    | `"output"`         | measured output `y_t` (float64); sets are on `[output_indices]`  |
    | `"applied_action"` | the action mapped into `U` (`step` only)                         |
    | `"action_clipped"` | whether the mapping changed the action (`step` only)             |
    | `"clearance"`      | distance (m) of the true footprint to the nearest obstacle       |
    | `"cost"`           | 1.0 if clearance < `d_min` or outside the workspace, else 0.0    |
    | `"collision"`      | the true footprint is in an obstacle or outside the workspace    |
    | `"is_success"`     | the true position is in the target set                           |

    ``"cost"`` follows Safety-Gymnasium; ``"clearance"``, ``"cost"``, ``"collision"`` and
    ``"is_success"`` are of the *true* position, ``"output"`` is measured (noisy). A body
    (``footprint=``) counts the walls as obstacles: its clearance is to the nearest obstacle or
    wall; a point's walls are the workspace's edge only (the paper's model).

    Parameters
    ----------
    robot : RobotModel
        The robot's model (its ``dt`` is the env's sampling period, s).
    scene : str or Scene
        Scene name (see ``safe_deepc_gym.scenes.SCENE_NAMES``) or a Scene of dimension
        ``position_dim``.
    process_noise_std, measurement_noise_std : float
        Standard deviations (>= 0) of the Gaussian process / measurement noise; their meaning
        (units, which components) is documented by each subclass.
    terminate_on_collision : bool
        End the episode when the true position leaves the workspace or enters an obstacle.
    render_mode : {None, "rgb_array", "human"}
        Rendering mode.
    footprint, appearing_obstacle, moving_obstacles
        The body ``info`` measures (:mod:`~.footprint`, default a point); obstacles added
        after a step of each episode (:mod:`~.obstacle_events`); obstacles that move
        (:mod:`~.moving_obstacles`: then ``info`` has ``"cost_cause"``, ``"moving_obstacles"``).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    #: dimension of the position (2 or 3); scenes must have this dimension
    position_dim: ClassVar[int] = 2
    #: length of the observation vector
    obs_dim: ClassVar[int] = 4
    #: length of the output: the first ``output_dim`` entries of the state are measured
    output_dim: ClassVar[int] = 2
    #: state entries the process noise is added to
    process_noise_indices: ClassVar[tuple[int, ...]] = (0, 1)
    #: indices of ``info["output"]`` holding the position (the scene's coordinates)
    output_indices: np.ndarray
    #: the input set ``U`` as a polytope ``{u : F_u u <= f_u}``
    input_set: Polytope
    #: robot footprint (length, width) in m for rendering, or None for a marker
    footprint_m: tuple[float, float] | None = None

    def __init__(
        self,
        robot: RobotModel,
        scene: str | Scene,
        process_noise_std: float,
        measurement_noise_std: float,
        terminate_on_collision: bool,
        render_mode: str | None,
        footprint: Any = "point",
        appearing_obstacle: Any = None,
        moving_obstacles: Any = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r} is not supported; use one of "
                             f"{self.metadata['render_modes']} or None.")
        self.render_mode = render_mode
        self.robot = robot
        self.dt = float(robot.dt)
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self.dt))}
        self.process_noise_std = check_noise_std("process_noise_std", process_noise_std)
        self.measurement_noise_std = check_noise_std("measurement_noise_std", measurement_noise_std)
        self.terminate_on_collision = bool(terminate_on_collision)
        self.output_indices = np.arange(self.position_dim)
        self._renderer: Any = None
        body = None if self.footprint_m is None else Footprint.box(self.footprint_m)
        self.footprint = as_footprint(footprint, dim=self.position_dim, body=body)
        self.moving_obstacles = MovingObstacles(moving_obstacles, self.position_dim, self.dt,
                                                self.input_set, self.footprint)
        sc = self._check_scene(scene)
        self._obs_box = self._observation_box(*position_box(sc))
        self.observation_space = self._obs_box.space
        self._set_scene(sc)
        self._events = ObstacleEvents(appearing_obstacle)
        self._state = [0.0] * robot.state_dim
        self._noise: list[float] = []
        self._noise_i = 0
        self._trajectory: list[tuple[float, ...]] = []
        self._safe_sets: tuple[Polytope, ...] = ()
        self._prev_dist = 0.0
        self._p_before: list[float] = []  # the position before the step (cost causes)

    # ------------------------------------------------------------------ the robot
    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        """Map an action into ``U``; return ``(applied, clipped)`` (each subclass)."""
        raise NotImplementedError

    def _extra_observation(self, state: list[float]) -> list[float]:
        """Entries between the output and the target offset in the observation (none here)."""
        return []

    def _observation_box(self, lo: np.ndarray, hi: np.ndarray) -> ObservationBox:
        """Bounds of ``[output, extra, offset]``, positions in ``[lo, hi]`` (envs.observation)."""
        ext = (hi - lo).tolist()
        return ObservationBox([*lo, *(-e for e in ext)], [*hi, *ext], lo, hi)

    def _reset_state(self, start: np.ndarray) -> None:
        """Put the robot at rest at ``start``."""
        self._state = [float(v) for v in start] + [0.0] * (self.robot.state_dim - len(start))

    def _advance(self, u: list[float]) -> list[float]:
        """Advance the true state by one step (process noise included); return the position."""
        s = self.robot.step_list(self._state, u)
        std = self.process_noise_std
        if std:
            idx = self.process_noise_indices
            w = self._normals(len(idx))
            for k, i in enumerate(idx):
                s[i] += std * w[k]
        self._state = s
        return s[: self.position_dim]

    def _measure(self) -> tuple[list[float], list[float]]:
        """``(output, observation)`` of the true state (measurement noise included).

        The observation is ``[output, extra, target centre - measured position]``.
        """
        s = self._state
        y = s[: self.output_dim]
        std = self.measurement_noise_std
        if std:
            w = self._normals(len(y))
            y = [a + std * b for a, b in zip(y, w)]  # noqa: B905
        c = self._geometry.target_center
        offset = [c[i] - y[i] for i in range(self.position_dim)]
        return y, [*y, *self._extra_observation(s), *offset]

    @property
    def equilibrium_input(self) -> np.ndarray:
        """The "stop" input, in ``U``, that holds the robot at rest: zero velocity here."""
        return np.zeros(self.input_set.dim)

    # ------------------------------------------------------------------ scene handling
    def _check_scene(self, scene: Any) -> Scene:
        if scene is None:
            raise ValueError(f"scene=None; pass a scene name (e.g. "
                             f"{self._default_scene_name()!r}) or a Scene.")
        sc = resolve_scene(scene)
        if sc.dim != self.position_dim:
            raise ValueError(f"{type(self).__name__} needs a {self.position_dim}-D scene, got "
                             f"the {sc.dim}-D scene {sc.name or sc!r}; pick a "
                             f"{self.position_dim}-D scene.")
        return sc

    def _default_scene_name(self) -> str:
        return "six_obstacles" if self.position_dim == 2 else "quadcopter_walls"

    def _set_scene(self, scene: Scene) -> None:
        self._obs_box.check_scene(scene, type(self).__name__)
        self.scene = scene
        self.footprint_scene = footprint_scene(scene, self.footprint)  # planning's scene
        self._geometry = footprint_cache(scene, self.footprint)
        if self._renderer is not None:  # static artists depend on the scene
            self._renderer.close()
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
                raise ValueError(f"safe set {i} must be a {self.scene.dim}-D Polytope, got "
                                 f"{s!r}; pass Polytope objects in the scene's coordinates.")
        self._safe_sets = sets
        if self._renderer is not None:
            self._renderer.set_safe_sets(sets)

    @property
    def trajectory(self) -> tuple[tuple[float, ...], ...]:
        """True positions of the episode so far (recorded only with a ``render_mode``)."""
        return tuple(self._trajectory)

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
            ``"scene"``: a scene name or Scene that replaces the current one (it stays; its
            workspace must fit the observation bounds fixed at construction, else ValueError);
            ``"random_start"``: if True, start at a uniformly drawn point of the workspace at
            least ``d_min`` from every obstacle and outside the target;
            ``"start"``: an explicit start position (in the workspace, not in an obstacle).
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
        self._events.reset(self)  # the scene without the obstacles that appeared
        if opts.get("start") is not None and opts.get("random_start"):
            raise ValueError("pass either options['start'] or options['random_start'], not both.")
        if opts.get("start") is not None:
            start = self._geometry.check_start(opts["start"])
        elif opts.get("random_start"):
            start = self._geometry.random_start(self.np_random)
        else:
            start = np.array(self.scene.start, dtype=np.float64)
        self._reset_state(start)
        self.moving_obstacles.reset(self.scene, start, self.np_random)
        p = self._p_before = start.tolist()
        self._prev_dist = self._geometry.dist_to_target(p)
        output, obs = self._measure()
        self._trajectory = [tuple(p)] if self.render_mode is not None else []
        info = self._info(p, output)
        if self.render_mode == "human":
            self.render()
        return self._obs_box.clip(obs), info

    def step(self, action: Any) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Apply ``action`` (mapped into ``U``) for one sampling period; see the class doc."""
        u, clipped = self._map_action(action)
        self._p_before = self._state[: self.position_dim]
        p = self._advance(u)
        self._events.step(self)
        self.moving_obstacles.step()
        output, obs = self._measure()
        info = self._info(p, output, applied_action=np.array(u), action_clipped=clipped)
        dist = self._geometry.dist_to_target(p)
        reward = REWARD_PROGRESS_PER_M * (self._prev_dist - dist)
        self._prev_dist = dist
        if info["is_success"]:
            reward += REWARD_SUCCESS
        if info["collision"]:
            reward += REWARD_COLLISION
        if self.render_mode is not None:
            self._trajectory.append(tuple(p))
            if self.render_mode == "human":
                self.render()
        terminated = info["is_success"] or (info["collision"] and self.terminate_on_collision)
        return self._obs_box.clip(obs), reward, terminated, False, info

    def _info(self, p: list[float], output: list[float], **action: Any) -> dict[str, Any]:
        """The ``info`` dict of the true position ``p`` (see the class doc)."""
        clearance = self._geometry.clearance(p)
        in_ws = self._geometry.in_workspace(p)
        info = {"output": np.array(output), **action, "clearance": clearance,
                "cost": 0.0 if (in_ws and clearance >= self.scene.d_min) else 1.0,
                "collision": (not in_ws) or clearance <= 0.0,
                "is_success": self._geometry.in_target(p)}
        if self.moving_obstacles:  # their true positions now
            self.moving_obstacles.amend(info, p, self._p_before, self._geometry.clearance,
                                        self.scene.d_min, in_ws)
        return info

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """The scene, safe sets and trajectory: an ``(H, W, 3)`` uint8 frame ("rgb_array")."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode="
                            "'rgb_array' or 'human' to gym.make.")
            return None
        if self._renderer is None:
            from safe_deepc_gym.envs.rendering import SceneRenderer

            self._renderer = SceneRenderer(self.scene, human=self.render_mode == "human",
                                           footprint_m=self.footprint_m,
                                           fps=self.metadata["render_fps"])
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
        A ``SafeDeePC-*`` environment, possibly wrapped (``env.unwrapped`` is returned).

    Raises
    ------
    TypeError
        If ``env.unwrapped`` is not a :class:`SafeDeePCEnv`.
    """
    base = env.unwrapped
    if not isinstance(base, SafeDeePCEnv):
        raise TypeError(f"expected a SafeDeePC-* environment, got {type(base).__name__}; "
                        "create it with gym.make('SafeDeePC-...').")
    return base
