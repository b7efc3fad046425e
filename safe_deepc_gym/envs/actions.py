"""Action and noise arguments of the envs: parsing, the input sets ``U`` and the map into them.

An env accepts any action of the right length and applies its image in ``U``:

* the planar velocity robots (point robot, mecanum base) have the diamond
  ``U = {u : |u_1| + |u_2| <= v_max}`` (m/s) and scale an action outside it radially onto its
  boundary, ``u / max(1, |u|_1 / v_max)``, which keeps the direction;
* the quadcopter has the box ``U = [0, T_max]^4`` (N) and clips each rotor thrust (with
  ``normalize_actions=True`` the box ``[-1, 1]^4``, mapped affinely onto the thrusts).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from safe_deepc_gym.geometry import Polytope

__all__ = [
    "action_floats",
    "check_noise_std",
    "clip_to_box",
    "l1_ball_polytope",
    "map_to_l1_ball",
    "velocity_input",
]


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


def velocity_input(v_max: float) -> tuple[Polytope, spaces.Box]:
    """Input set (the diamond of radius ``v_max``) and action space of a planar velocity robot."""
    return l1_ball_polytope(v_max), spaces.Box(-v_max, v_max, shape=(2,), dtype=np.float32)


def map_to_l1_ball(u: list[float], radius: float) -> tuple[list[float], bool]:
    """Scale ``u`` radially onto the diamond ``|u_1| + |u_2| <= radius`` if it lies outside.

    Returns ``(u / max(1, |u|_1 / radius), clipped)``: the direction is kept.
    """
    n1 = abs(u[0]) + abs(u[1])
    if n1 > radius:
        s = radius / n1
        return [u[0] * s, u[1] * s], True
    return u, False


def clip_to_box(u: list[float], upper: float, lower: float = 0.0) -> tuple[list[float], bool]:
    """Clip every entry of ``u`` (in place) to ``[lower, upper]``; return ``(u, clipped)``."""
    clipped = False
    for k, a in enumerate(u):
        if a < lower:
            u[k] = lower
            clipped = True
        elif a > upper:
            u[k] = upper
            clipped = True
    return u, clipped
