"""Old import paths of names that moved to another room: lazy, deprecated re-exports.

A module whose names moved up a floor (e.g. the baselines, out of ``control/``) cannot import
their new home without breaking the one-way import rule. It keeps working through a module
``__getattr__`` (PEP 562) that imports the new module only when an old name is used, and warns
once per name with the new path.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["moved_names"]


def moved_names(old: str, new: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that resolves ``name`` from ``new[name]`` (a module path).

    Parameters
    ----------
    old : str
        The old module path (for the warning).
    new : mapping of str to str
        Each moved name and the module it lives in now.
    """

    def __getattr__(name: str) -> Any:
        if name not in new:
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        warnings.warn(f"{old}.{name} moved to {new[name]}.{name}; import it from there",
                      DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(new[name]), name)

    return __getattr__
