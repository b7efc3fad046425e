"""Progress display of long work: a tqdm bar on stderr when asked for, nothing otherwise.

Library calls take ``progress=False`` by default (tests and scripts stay quiet); the command line
turns it on. Without tqdm installed (it comes with the ``rl`` extra) a bar is a no-op and one
``INFO`` log record says so.
"""

from __future__ import annotations

import logging
from typing import Any, SupportsFloat

import gymnasium as gym

__all__ = ["ProgressBar", "StepProgress"]

_log = logging.getLogger(__name__)


class ProgressBar:
    """A tqdm bar (on stderr) or, when disabled or tqdm is missing, nothing.

    Parameters
    ----------
    total : int or None
        Expected number of updates (None: a counter).
    desc : str
        Label in front of the bar.
    enabled : bool
        Show it (False: every method is a no-op).
    unit : str
        Name of one update.
    """

    def __init__(self, total: int | None, desc: str, *, enabled: bool = True,
                 unit: str = "step") -> None:
        self._bar: Any = None
        if not enabled:
            return
        try:
            from tqdm.auto import tqdm
        except ImportError:  # pragma: no cover - tqdm is in the rl and test extras
            _log.info("progress display off: tqdm is not installed (pip install tqdm)")
            return
        self._bar = tqdm(total=total, desc=desc, unit=unit, leave=False, dynamic_ncols=True)

    def update(self, n: int = 1) -> None:
        """Advance by ``n``."""
        if self._bar is not None:
            self._bar.update(n)

    def reset(self, total: int | None, desc: str) -> None:
        """Start again at 0 with a new ``total`` and label (the next phase of the work)."""
        if self._bar is not None:
            self._bar.reset(total=total)
            self._bar.set_description_str(desc)

    def close(self) -> None:
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class StepProgress(gym.Wrapper):  # type: ignore[type-arg]
    """Counts the env's steps on a :class:`ProgressBar`; changes nothing else.

    Parameters
    ----------
    env : gymnasium.Env
        The env (wrap it inside any wrapper with attributes of its own, e.g. a velocity loop).
    desc : str
        Label of the first phase.
    enabled : bool
        Show the bar.
    """

    def __init__(self, env: gym.Env, desc: str = "steps",  # type: ignore[type-arg]
                 *, enabled: bool = True) -> None:
        super().__init__(env)
        self.bar = ProgressBar(None, desc, enabled=enabled)

    def phase(self, desc: str, total: int | None = None) -> None:
        """Count the next phase of the work (e.g. data collection, then the episode)."""
        self.bar.reset(total, desc)

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step the env and count it."""
        out = self.env.step(action)
        self.bar.update()
        return out

    def close(self) -> None:
        """Close the bar and the env."""
        self.bar.close()
        super().close()
