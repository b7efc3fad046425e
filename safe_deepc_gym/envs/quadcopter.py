"""``SafeDeePC-Quadcopter-v0``: the quadcopter of Sec. 6.1 flying through two walls."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from safe_deepc_gym.dynamics import QUADCOPTER_MODELS, Quadcopter, QuadcopterParams
from safe_deepc_gym.envs.actions import action_floats, clip_to_box
from safe_deepc_gym.envs.base import SafeDeePCEnv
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

    ``Box(0, T_max, (4,), float32)`` with ``T_max`` = 2.4525 N: the **absolute** thrust of each
    rotor in N (hover is ``m g / 4`` = 1.226 N each). The input set is the box
    ``U = [0, T_max]^4`` (``env.unwrapped.input_set``); an action outside it is clipped
    componentwise to ``[0, T_max]`` and ``info["action_clipped"]`` is True.

    | Num | Action              | Min | Max   | Unit |
    | --- | ------------------- | --- | ----- | ---- |
    | 0   | thrust rotor 1 (+x) | 0   | T_max | N    |
    | 1   | thrust rotor 2 (+y) | 0   | T_max | N    |
    | 2   | thrust rotor 3 (-x) | 0   | T_max | N    |
    | 3   | thrust rotor 4 (-y) | 0   | T_max | N    |

    ## Observation Space

    ``Box(-inf, inf, (15,), float32)``:

    | Num   | Observation                                | Unit  |
    | ----- | ------------------------------------------ | ----- |
    | 0-2   | measured position x, y, z                  | m     |
    | 3-5   | measured velocity vx, vy, vz (world frame) | m/s   |
    | 6-8   | measured roll, pitch, yaw (ZYX Euler)      | rad   |
    | 9-11  | measured body rates p, q, r                | rad/s |
    | 12-14 | target center - measured position          | m     |

    ## Info

    ``info["output"]`` is the measured 12-state (float64), as the paper uses the state as output;
    the scene's sets are defined on ``output_indices = [0, 1, 2]``. The other entries are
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
    ) -> None:
        if dynamics not in QUADCOPTER_MODELS:
            raise ValueError(
                f"dynamics={dynamics!r} is not a quadcopter model; use one of "
                f"{list(QUADCOPTER_MODELS)}."
            )
        self.dynamics = dynamics
        robot = Quadcopter(params, model=dynamics)
        self._tmax = float(robot.params.max_thrust_n)
        self.input_set = Polytope.from_bounds(np.zeros(4), np.full(4, self._tmax))
        self.action_space = spaces.Box(0.0, self._tmax, shape=(4,), dtype=np.float32)
        super().__init__(robot, scene, process_noise_std, measurement_noise_std,
                         terminate_on_collision, render_mode)

    @property
    def hover_thrust_n(self) -> float:
        """Thrust per rotor (N) that holds the quadcopter in hover."""
        return self.robot.hover_thrust_n

    @property
    def equilibrium_input(self) -> np.ndarray:
        """The "stop" input: the hover thrust ``m g / 4`` on each rotor (N), in ``U``."""
        return np.full(4, self.hover_thrust_n)

    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        return clip_to_box(action_floats(action, 4), self._tmax)
