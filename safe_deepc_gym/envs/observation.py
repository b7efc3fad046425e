"""Finite observation bounds of the envs: the workspace box widened by a margin, and clipping.

Every ``SafeDeePC-*`` observation is ``[output, extra, target centre - measured position]``
(:class:`~safe_deepc_gym.envs.base.SafeDeePCEnv`). Its declared bounds are

* positions: the bounding box ``[lo, hi]`` of the workspace of the scene the env was made with,
  widened by :data:`OBS_MARGIN_M` on every side (room for measurement noise and for the step
  that leaves the workspace);
* target offsets: ``+-(hi - lo)`` of that widened box (the target centre lies in the workspace,
  so the offset of any position in the box is inside);
* the other entries (velocities, angles, rates): the robot's limits, set by each env.

The observation is clipped to these bounds, so it always lies in ``observation_space``; only a
robot far outside its workspace (possible with ``terminate_on_collision=False`` or process noise)
reaches them. ``info["output"]``, what the controllers and the shield read, is never clipped.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from safe_deepc_gym.scenes import Scene

__all__ = ["OBS_MARGIN_M", "ObservationBox", "position_box"]

#: Margin (m) added on every side of the workspace's bounding box for the position bounds.
OBS_MARGIN_M = 1.0


def position_box(scene: Scene, margin: float = OBS_MARGIN_M) -> tuple[np.ndarray, np.ndarray]:
    """The bounding box of ``scene``'s workspace widened by ``margin`` (m) on every side."""
    lo, hi = scene.workspace.bounds
    return (np.asarray(lo, dtype=np.float64) - margin,
            np.asarray(hi, dtype=np.float64) + margin)


class ObservationBox:
    """The observation space of an env and the clipping of its observations into it.

    Parameters
    ----------
    low, high : sequence of float
        Finite bounds of each observation entry (``low <= high``).
    position_low, position_high : array_like
        The position bounds (a scene's workspace must fit in them, :meth:`check_scene`).
    """

    def __init__(self, low: Sequence[float], high: Sequence[float],
                 position_low: np.ndarray, position_high: np.ndarray) -> None:
        lo = np.asarray(low, dtype=np.float32)
        hi = np.asarray(high, dtype=np.float32)
        if lo.shape != hi.shape or not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
                                        and np.all(lo <= hi)):
            raise ValueError(f"observation bounds must be finite with low <= high, got low={lo}, "
                             f"high={hi}")
        self.low, self.high = lo, hi
        self.position_low = np.asarray(position_low, dtype=np.float64)
        self.position_high = np.asarray(position_high, dtype=np.float64)
        self.space = spaces.Box(lo, hi, dtype=np.float32)

    def clip(self, obs: Sequence[float]) -> np.ndarray:
        """``obs`` as float32, clipped to the bounds (it then lies in :attr:`space`)."""
        a = np.array(obs, dtype=np.float32)
        return np.clip(a, self.low, self.high, out=a)

    def check_scene(self, scene: Scene, env_name: str) -> None:
        """Raise ``ValueError`` if ``scene``'s workspace does not fit in the position bounds."""
        lo, hi = scene.workspace.bounds
        if np.all(lo >= self.position_low) and np.all(hi <= self.position_high):
            return
        raise ValueError(
            f"the workspace [{np.round(lo, 4).tolist()}, {np.round(hi, 4).tolist()}] of scene "
            f"{scene.name or 'given'} does not fit the observation bounds of this {env_name} "
            f"(positions in [{np.round(self.position_low, 4).tolist()}, "
            f"{np.round(self.position_high, 4).tolist()}], fixed when the env was made); "
            f"make the env with this scene instead: gym.make(id, scene=...)."
        )
