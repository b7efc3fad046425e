"""``SafeDeePC-Mecanum-v0``: the four-wheel mecanum robot of Sec. 7 in the lab scene."""

from __future__ import annotations

from typing import Any

import numpy as np

from safe_deepc_gym.dynamics import MecanumParams, MecanumRobot
from safe_deepc_gym.envs.actions import action_floats, map_to_l1_ball, velocity_input
from safe_deepc_gym.envs.base import SafeDeePCEnv
from safe_deepc_gym.envs.observation import ObservationBox
from safe_deepc_gym.scenes import Scene


class MecanumEnv(SafeDeePCEnv):
    """Omni-directional mecanum robot with motor lag and a noisy VIO position (Sec. 7).

    ## Description

    The 0.5 m x 0.4 m four-wheel mecanum robot of the paper's experiment drives in the
    3.6 m x 1.5 m lab (scene ``mecanum_lab``; any 2-D scene can be selected). A body-velocity
    command is turned into four wheel-speed commands (inverse kinematics), saturated, followed by
    the wheel motors with a first-order lag, and mapped back to the body velocity (forward
    kinematics); the heading stays fixed. The position is measured with Gaussian noise, as a
    visual-inertial odometry (VINS-Fusion) estimate would be. See
    ``safe_deepc_gym.dynamics.mecanum`` for the equations and ``MecanumParams`` for the
    parameters (units in the names). Sampling period 0.1 s.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the body-velocity command in m/s. The true input set is
    ``U = {u : |v_x| + |v_y| <= 1 m/s}`` (the motor drive limit, ``env.unwrapped.input_set``);
    an action outside ``U`` is scaled radially onto its boundary, ``u / max(1, |u|_1)``, and
    ``info["action_clipped"]`` is True; ``info["applied_action"]`` is the applied command.

    | Num | Action      | Min | Max | Unit |
    | --- | ----------- | --- | --- | ---- |
    | 0   | v_x command | -1  | 1   | m/s  |
    | 1   | v_y command | -1  | 1   | m/s  |

    ## Observation Space

    ``Box(low, high, (6,), float32)``, clipped to these bounds; ``[lo, hi]`` is the bounding box
    of the workspace widened by ``OBS_MARGIN_M`` = 1 m (a position there is far outside the
    workspace: the episode has ended, unless ``terminate_on_collision=False``), ``v_lim`` the
    rim speed ``wheel_radius_m * max_wheel_speed_rad_s`` = 1 m/s, which the saturated wheels
    never exceed; ``info["output"]`` is not clipped:

    | Num | Observation                          | Min          | Max       | Unit |
    | --- | ------------------------------------ | ------------ | --------- | ---- |
    | 0   | measured x (VIO)                     | lo_x         | hi_x      | m    |
    | 1   | measured y (VIO)                     | lo_y         | hi_y      | m    |
    | 2   | v_x from wheel odometry (noise-free) | -v_lim       | v_lim     | m/s  |
    | 3   | v_y from wheel odometry (noise-free) | -v_lim       | v_lim     | m/s  |
    | 4   | target center x - measured x         | -(hi_x-lo_x) | hi_x-lo_x | m    |
    | 5   | target center y - measured y         | -(hi_y-lo_y) | hi_y-lo_y | m    |

    ## Info

    ``info["output"]`` is the VIO position estimate (float64, ``output_indices = [0, 1]``);
    ``"cost"``, ``"clearance"``, ... follow :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv`.

    ## Rewards

    Those of :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv`, computed on the robot's true (not
    the estimated) position: progress 10 per m, +10 at the target, -10 per collision step.

    ## Starting State

    At rest at the scene's start (``options``: ``"random_start"``, ``"start"``, ``"scene"``, as
    in ``SafeDeePC-Workspace2D-v0``).

    ## Episode End

    Terminates when the true position enters the target set, or (if
    ``terminate_on_collision``) when it enters an obstacle or leaves the workspace. Truncated by
    the time limit (300 steps = 30 s when made with ``gym.make``).

    ## Arguments

    | Argument                 | Default         | Meaning                                     |
    | ------------------------ | --------------- | ------------------------------------------- |
    | `scene`                  | `"mecanum_lab"` | scene name or `Scene` (2-D)                 |
    | `params`                 | `None`          | `MecanumParams` (wheels, motor lag, limits) |
    | `process_noise_std`      | `0.0`           | std of additive position noise per step (m) |
    | `measurement_noise_std`  | `0.005`         | std of the VIO position noise (m)           |
    | `terminate_on_collision` | `True`          | end the episode on collision                |
    | `render_mode`            | `None`          | `"rgb_array"` or `"human"`                  |
    | `footprint`              | `"point"`       | `"body"`: the 0.5 m x 0.4 m body (below)    |
    | `appearing_obstacle`     | `None`          | `(Polytope, step)`: added after that step   |
    | `moving_obstacles`       | `None`          | n, or a spec: `envs.moving_obstacles`       |

    ``footprint="body"`` makes ``info["clearance"]``/``"cost"``, the planner, the policy and the
    shield use the real body (exact: the heading is fixed, the body and the lab's blocks are
    boxes; ``safe_deepc_gym.envs.footprint``). The default stays the paper's point with
    ``d_min`` = 0.25 m ("half the robot's length"): the paper's start (0.1, 0.1) puts the body
    0.15 m through the lab wall, so the body needs a start and ``d_min`` of its own
    (``docs/beyond_the_paper.md``).
    """

    position_dim = 2
    obs_dim = 6
    robot: MecanumRobot

    def __init__(
        self,
        scene: str | Scene = "mecanum_lab",
        params: MecanumParams | None = None,
        process_noise_std: float = 0.0,
        measurement_noise_std: float = 0.005,
        terminate_on_collision: bool = True,
        render_mode: str | None = None,
        footprint: Any = "point",
        appearing_obstacle: Any = None,
        moving_obstacles: Any = None,
    ) -> None:
        robot = MecanumRobot(params)
        p = robot.params
        self._vmax = float(p.max_speed_l1_m_s)
        self.footprint_m = (p.body_length_m, p.body_width_m)
        self.input_set, self.action_space = velocity_input(self._vmax)
        super().__init__(robot, scene, process_noise_std, measurement_noise_std,
                         terminate_on_collision, render_mode, footprint,
                         appearing_obstacle, moving_obstacles)

    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        return map_to_l1_ball(action_floats(action, 2), self._vmax)

    def _extra_observation(self, state: list[float]) -> list[float]:
        return list(self.robot.body_velocity(state))

    def _observation_box(self, lo: np.ndarray, hi: np.ndarray) -> ObservationBox:
        p = self.robot.params
        v, ext = p.wheel_radius_m * p.max_wheel_speed_rad_s, (hi - lo).tolist()
        return ObservationBox([*lo, -v, -v, *(-e for e in ext)], [*hi, v, v, *ext], lo, hi)
