"""``SafeDeePC-Workspace2D-v0``: the point robot of Example 2.3 in a planar scene."""

from __future__ import annotations

from typing import Any

from safe_deepc_gym.dynamics import PointRobot, PointRobotParams
from safe_deepc_gym.envs.actions import action_floats, map_to_l1_ball, velocity_input
from safe_deepc_gym.envs.base import SafeDeePCEnv
from safe_deepc_gym.scenes import Scene


class Workspace2DEnv(SafeDeePCEnv):
    """Point robot among polytopic obstacles (Example 2.3 of the paper).

    ## Description

    A planar robot whose input is its velocity, ``y_{t+1} = y_t + dt u_t`` (``dt`` = 0.1 s),
    must reach the target set of a 2-D scene (default ``six_obstacles``) without coming closer
    than ``d_min`` to an obstacle. Any 2-D scene can be selected by name or as a ``Scene``.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: the velocity command in m/s. The true input set is the
    diamond ``U = {u : |v_x| + |v_y| <= 1}`` (``env.unwrapped.input_set``). An action outside
    ``U`` is scaled radially onto its boundary, ``u / max(1, |u|_1)``, and
    ``info["action_clipped"]`` is True; ``info["applied_action"]`` is the applied velocity.

    | Num | Action | Min | Max | Unit |
    | --- | ------ | --- | --- | ---- |
    | 0   | v_x    | -1  | 1   | m/s  |
    | 1   | v_y    | -1  | 1   | m/s  |

    ## Observation Space

    ``Box(low, high, (4,), float32)``, clipped to these bounds; ``[lo, hi]`` is the bounding box
    of the workspace widened by ``OBS_MARGIN_M`` = 1 m (a position there is far outside the
    workspace: the episode has ended, unless ``terminate_on_collision=False``);
    ``info["output"]`` is not clipped:

    | Num | Observation                  | Min          | Max       | Unit |
    | --- | ---------------------------- | ------------ | --------- | ---- |
    | 0   | measured x                   | lo_x         | hi_x      | m    |
    | 1   | measured y                   | lo_y         | hi_y      | m    |
    | 2   | target center x - measured x | -(hi_x-lo_x) | hi_x-lo_x | m    |
    | 3   | target center y - measured y | -(hi_y-lo_y) | hi_y-lo_y | m    |

    A scene given in ``reset(options={"scene": ...})`` must fit in ``[lo, hi]`` (else
    ``ValueError``): the bounds are fixed when the env is made.

    ## Info

    ``info["output"]`` is the measured position (float64), ``output_indices = [0, 1]``; the
    other keys are those of :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv`.

    ## Rewards

    The table of :class:`~safe_deepc_gym.envs.base.SafeDeePCEnv` on the point's true position:
    10 per m of progress to the target centre, +10 in the target, -10 per step in collision.

    ## Starting State

    The scene's start; ``reset(options={"random_start": True})`` draws a start uniformly in the
    free space (clearance >= ``d_min``), ``options={"start": p}`` sets one, and
    ``options={"scene": ...}`` switches the scene.

    ## Episode End

    Terminates when the true position enters the target set, or (if
    ``terminate_on_collision``) when it enters an obstacle or leaves the workspace. Truncated by
    the time limit (300 steps = 30 s when made with ``gym.make``).

    ## Arguments

    | Argument                 | Default           | Meaning                                     |
    | ------------------------ | ----------------- | ------------------------------------------- |
    | `scene`                  | `"six_obstacles"` | scene name or `Scene` (2-D)                 |
    | `params`                 | `None`            | `PointRobotParams` (dt, speed bound)        |
    | `process_noise_std`      | `0.0`             | std of additive position noise per step (m) |
    | `measurement_noise_std`  | `0.0`             | std of the position measurement noise (m)   |
    | `terminate_on_collision` | `True`            | end the episode on collision                |
    | `render_mode`            | `None`            | `"rgb_array"` or `"human"`                  |
    | `footprint`              | `"point"`         | a disc radius (m) or convex polygon vertices|
    | `appearing_obstacle`     | `None`            | `(Polytope, step)`: added after that step   |
    | `moving_obstacles`       | `None`            | n, or a spec: `envs.moving_obstacles`       |
    """

    position_dim = 2
    obs_dim = 4

    def __init__(
        self,
        scene: str | Scene = "six_obstacles",
        params: PointRobotParams | None = None,
        process_noise_std: float = 0.0,
        measurement_noise_std: float = 0.0,
        terminate_on_collision: bool = True,
        render_mode: str | None = None,
        footprint: Any = "point",
        appearing_obstacle: Any = None,
        moving_obstacles: Any = None,
    ) -> None:
        robot = PointRobot(params)
        self._vmax = float(robot.params.max_speed_l1_m_s)
        self.input_set, self.action_space = velocity_input(self._vmax)
        super().__init__(robot, scene, process_noise_std, measurement_noise_std,
                         terminate_on_collision, render_mode, footprint,
                         appearing_obstacle, moving_obstacles)

    def _map_action(self, action: Any) -> tuple[list[float], bool]:
        return map_to_l1_ball(action_floats(action, 2), self._vmax)
