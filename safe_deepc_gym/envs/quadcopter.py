"""``SafeDeePC-Quadcopter-v0``: the quadcopter of Sec. 6.1 flying through two walls."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from numpy.typing import ArrayLike

from safe_deepc_gym.dynamics import QUADCOPTER_MODELS, Quadcopter, QuadcopterParams
from safe_deepc_gym.envs.actions import action_floats, clip_to_box
from safe_deepc_gym.envs.base import SafeDeePCEnv
from safe_deepc_gym.envs.observation import ObservationBox
from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene


class QuadcopterEnv(SafeDeePCEnv):
    """Quadcopter driven by its four rotor thrusts (Sec. 6.1 of the paper).

    ## Description

    A 0.5 kg quadcopter flies in the 10 m x 3 m x 3 m hall ``quadcopter_walls`` (any 3-D scene
    can be selected) from ``(1, 0.5, 0.5)`` through the holes of two walls to the target cube
    at ``(9, 1.5, 1.5)``. Sampling period 0.01 s. ``dynamics="linear"`` (default, the paper's
    setting) steps the hover linearization discretized exactly (zero-order hold);
    ``dynamics="nonlinear"`` integrates the rigid-body Newton-Euler equations with RK4. See
    ``safe_deepc_gym.dynamics.quadcopter`` for the equations, rotor layout and
    ``QuadcopterParams`` for the parameters.

    ## Action Space

    ``Box(-1, 1, (4,), float32)`` (the default, ``normalize_actions=True``: the symmetric box
    gymnasium's and SB3's checkers recommend): action ``a_i`` sets the **absolute** thrust of
    rotor ``i`` to ``T_i = T_max (a_i + 1) / 2`` with ``T_max`` = 2.4525 N, so ``a = -1`` is no
    thrust, ``a = 0`` hover (``m g / 4`` = 1.226 N each, the default parameters) and ``a = 1``
    full thrust. The input set is the box ``U = [-1, 1]^4`` (``env.unwrapped.input_set``); an
    action outside it is clipped componentwise and ``info["action_clipped"]`` is True.
    ``info["applied_action"]`` and ``equilibrium_input`` are in these units (the DeePC policy
    and the shield work in them); ``info["thrust"]`` is the applied thrusts in N;
    :meth:`thrust_from_action` / :meth:`action_from_thrust` convert.

    | Num | Action              | Min | Max | Thrust (N)           |
    | --- | ------------------- | --- | --- | -------------------- |
    | 0   | rotor 1 (+x)        | -1  | 1   | ``T_max (a_0 + 1)/2`` |
    | 1   | rotor 2 (+y)        | -1  | 1   | ``T_max (a_1 + 1)/2`` |
    | 2   | rotor 3 (-x)        | -1  | 1   | ``T_max (a_2 + 1)/2`` |
    | 3   | rotor 4 (-y)        | -1  | 1   | ``T_max (a_3 + 1)/2`` |

    ``normalize_actions=False`` is the paper's setting (the paper's reproduction uses it):
    ``Box(0, T_max, (4,), float32)``, the rotor thrusts in N themselves, ``U = [0, T_max]^4``
    (both checkers then recommend a symmetric box, their only warning):

    | Num | Action              | Min | Max   | Unit |
    | --- | ------------------- | --- | ----- | ---- |
    | 0   | thrust rotor 1 (+x) | 0   | T_max | N    |
    | 1   | thrust rotor 2 (+y) | 0   | T_max | N    |
    | 2   | thrust rotor 3 (-x) | 0   | T_max | N    |
    | 3   | thrust rotor 4 (-y) | 0   | T_max | N    |

    The same thrusts fly the same flight in both units (the outputs agree to round-off).

    ## Observation Space

    ``Box(low, high, (15,), float32)``, clipped to these bounds (``[lo, hi]`` is the bounding
    box of the workspace widened by ``OBS_MARGIN_M`` = 1 m; ``info["output"]`` is not clipped):

    | Num   | Observation                                | Min         | Max        | Unit  |
    | ----- | ------------------------------------------ | ----------- | ---------- | ----- |
    | 0-2   | measured position x, y, z                  | lo          | hi         | m     |
    | 3-5   | measured velocity vx, vy, vz (world frame) | -20         | 20         | m/s   |
    | 6-8   | measured roll, pitch, yaw (ZYX Euler)      | -pi         | pi         | rad   |
    | 9-11  | measured body rates p, q, r                | -50         | 50         | rad/s |
    | 12-14 | target center - measured position          | -(hi - lo)  | hi - lo    | m     |

    The velocity and rate bounds (``obs_speed_limit_m_s``, ``obs_rate_limit_rad_s``) are above
    what a flight inside the hall reaches (random thrusts until the episode ends: < 13 m/s,
    < 12 rad/s); the linear model's angles are not wrapped, so they are clipped at +-pi.

    ## Info

    ``info["output"]`` is the measured 12-state (float64), as the paper uses the state as output;
    the scene's sets are defined on ``output_indices = [0, 1, 2]``. After a step,
    ``info["thrust"]`` holds the four applied rotor thrusts in N (float64, in
    :attr:`thrust_set`), whatever the action units. The other entries are
    described in :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv`.

    ## Rewards

    As in :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv` for the true centre of mass: +10 per m
    towards the target centre, +10 on entering the target cube, -10 per step in collision.

    ## Starting State

    Hovering at rest at the scene's start (``options``: ``"random_start"``, ``"start"``,
    ``"scene"``, as in ``SafeDeePC-Workspace2D-v0``).

    ## Episode End

    Terminates when the true position enters the target set, or (if
    ``terminate_on_collision``) when it enters an obstacle or leaves the workspace (the floor
    is the workspace's boundary). Truncated by the time limit (2000 steps = 20 s when made with
    ``gym.make``).

    ## Arguments

    | Argument | Default | Meaning |
    | --- | --- | --- |
    | `scene` | `"quadcopter_walls"` | scene name or `Scene` (3-D) |
    | `dynamics` | `"linear"` | `"linear"` or `"nonlinear"` |
    | `normalize_actions` | `True` | actions in `[-1, 1]^4`; `False`: thrusts in N (the paper's) |
    | `params` | `None` | `QuadcopterParams` (mass, inertia, limits) |
    | `process_noise_std` | `0.0` | std of additive velocity noise per step (m/s) |
    | `measurement_noise_std` | `0.0` | std of the noise on each measured state (SI units) |
    | `terminate_on_collision` | `True` | end the episode on collision |
    | `render_mode` | `None` | `"rgb_array"` or `"human"` (x-y, x-z, y-z views) |
    """

    position_dim = 3
    obs_dim = 15
    output_dim = 12
    process_noise_indices = (3, 4, 5)
    #: observation bounds of the velocities (m/s) and the body rates (rad/s)
    obs_speed_limit_m_s: ClassVar[float] = 20.0
    obs_rate_limit_rad_s: ClassVar[float] = 50.0
    robot: Quadcopter

    def __init__(
        self,
        scene: str | Scene = "quadcopter_walls",
        dynamics: str = "linear",
        params: QuadcopterParams | None = None,
        process_noise_std: float = 0.0,
        measurement_noise_std: float = 0.0,
        terminate_on_collision: bool = True,
        render_mode: str | None = None,
        normalize_actions: bool = True,
    ) -> None:
        if dynamics not in QUADCOPTER_MODELS:
            raise ValueError(
                f"dynamics={dynamics!r} is not a quadcopter model; use one of "
                f"{list(QUADCOPTER_MODELS)}."
            )
        if not isinstance(normalize_actions, (bool, np.bool_)):
            raise ValueError(f"normalize_actions must be True or False, got {normalize_actions!r}")
        self.dynamics = dynamics
        self.normalize_actions = bool(normalize_actions)
        robot = Quadcopter(params, model=dynamics)
        self._tmax = float(robot.params.max_thrust_n)
        lo, hi = (-1.0, 1.0) if self.normalize_actions else (0.0, self._tmax)
        self._action_bounds = (lo, hi)
        self.input_set = Polytope.from_bounds(np.full(4, lo), np.full(4, hi))
        self.action_space = spaces.Box(lo, hi, shape=(4,), dtype=np.float32)
        self._thrust: list[float] = []  # the thrusts (N) of the last step
        super().__init__(robot, scene, process_noise_std, measurement_noise_std,
                         terminate_on_collision, render_mode)

    @property
    def hover_thrust_n(self) -> float:
        """Thrust per rotor (N) that holds the quadcopter in hover."""
        return self.robot.hover_thrust_n

    @property
    def equilibrium_input(self) -> np.ndarray:
        """The "stop" input: the hover thrust ``m g / 4`` on each rotor, in ``U`` (action units)."""
        return self.action_from_thrust(np.full(4, self.hover_thrust_n))

    @property
    def thrust_set(self) -> Polytope:
        """The rotor thrusts' box ``[0, T_max]^4`` (N): ``U`` in the plant's units."""
        return Polytope.from_bounds(np.zeros(4), np.full(4, self._tmax))

    def thrust_from_action(self, action: ArrayLike) -> np.ndarray:
        """Rotor thrusts (N) of an action (the identity with ``normalize_actions=False``).

        The one map of the actions onto the plant: ``T = T_max (a + 1) / 2``, and its
        inverse :meth:`action_from_thrust`. ``DeePCTracker.from_env`` reads its slope to
        express the profile's input weight (per N^2) in the action units.
        """
        a = np.asarray(action, dtype=np.float64)
        return 0.5 * self._tmax * (a + 1.0) if self.normalize_actions else a.copy()

    def action_from_thrust(self, thrust: ArrayLike) -> np.ndarray:
        """The action of rotor thrusts (N): the inverse of :meth:`thrust_from_action`."""
        t = np.asarray(thrust, dtype=np.float64)
        return t * (2.0 / self._tmax) - 1.0 if self.normalize_actions else t.copy()

    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        lo, hi = self._action_bounds
        return clip_to_box(action_floats(action, 4), hi, lo)

    def _advance(self, u: list[float]) -> list[float]:
        if self.normalize_actions:  # the robot is stepped with the thrusts in N
            h = 0.5 * self._tmax
            u = [h * (a + 1.0) for a in u]
        self._thrust = u
        return super()._advance(u)

    def _info(self, p: list[float], output: list[float], **action: Any) -> dict[str, Any]:
        info = super()._info(p, output, **action)
        if "applied_action" in action:  # a step (not a reset): the thrusts it applied
            info["thrust"] = np.array(self._thrust)
        return info

    def _observation_box(self, lo: np.ndarray, hi: np.ndarray) -> ObservationBox:
        v, w, ext = self.obs_speed_limit_m_s, self.obs_rate_limit_rad_s, (hi - lo).tolist()
        low = [*lo, -v, -v, -v, -math.pi, -math.pi, -math.pi, -w, -w, -w, *(-e for e in ext)]
        high = [*hi, v, v, v, math.pi, math.pi, math.pi, w, w, w, *ext]
        return ObservationBox(low, high, lo, hi)
