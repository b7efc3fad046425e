"""Obstacles that appear in the middle of an episode (the envs' ``appearing_obstacle=`` option).

``appearing_obstacle=(polytope, step)`` (or a list of such pairs, or dicts with the keys
``"obstacle"`` and ``"step"``) adds the polytope to the env's scene after its ``step``-th step
of every episode; from then on ``info["clearance"]``/``"cost"``, ``env.scene`` and
``env.footprint_scene`` count it. ``reset`` restores the scene without it. The policy and the
shield see it by reading the scene again (``planning_scene(env)``); the tracker continues on a
repaired chain with ``tracker.set_plan(tracker.plan.update(scene, start=y))``
(``docs/beyond_the_paper.md``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from safe_deepc_gym.geometry import Polytope
from safe_deepc_gym.scenes import Scene, SceneError

__all__ = ["ObstacleEvents", "with_obstacles"]

_HELP = ("pass appearing_obstacle=(Polytope, step) with an integer step >= 1, a list of such "
         "pairs, or dicts {'obstacle': Polytope, 'step': int}")


def _pairs(spec: Any) -> list[tuple[Polytope, int]]:
    if spec is None:
        return []
    items = [spec] if isinstance(spec, tuple | Mapping) else list(spec)
    out = []
    for it in items:
        ob, k = (it.get("obstacle"), it.get("step")) if isinstance(it, Mapping) else (
            tuple(it) + (None, None))[:2]
        if not isinstance(ob, Polytope) or isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ValueError(f"appearing_obstacle: invalid entry {it!r}; {_HELP}")
        out.append((ob, int(k)))
    return out


def with_obstacles(scene: Scene, obstacles: list[Polytope]) -> Scene:
    """``scene`` with ``obstacles`` added (validated: start and target clear of them)."""
    try:
        return Scene(scene.workspace, (*scene.obstacles, *obstacles), scene.start, scene.target,
                     scene.d_min, scene.name)
    except SceneError as e:
        raise ValueError(f"appearing_obstacle does not fit scene {scene.name!r}: {e}") from None


class ObstacleEvents:
    """The schedule of appearing obstacles of one env (see the module docstring).

    Parameters
    ----------
    spec : None, (Polytope, int), dict or list of them
    """

    def __init__(self, spec: Any) -> None:
        self.items = _pairs(spec)
        self.t = 0
        self._base: Scene | None = None
        self._shown: Scene | None = None

    def reset(self, env: Any) -> None:
        """A new episode: the scene without the appeared obstacles (checked to take them)."""
        self.t = 0
        if not self.items:
            return
        if self._shown is not None and env.scene is self._shown and self._base is not None:
            env._set_scene(self._base)
        self._base = env.scene
        with_obstacles(env.scene, [ob for ob, _ in self.items])  # raises early, with the fix

    def step(self, env: Any) -> None:
        """After a step: add the obstacles due now."""
        self.t += 1
        due = [ob for ob, k in self.items if k == self.t]
        if due:
            self._shown = with_obstacles(env.scene, due)
            env._set_scene(self._shown)
