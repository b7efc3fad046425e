"""Validation shared by the parameter dataclasses: every field a finite number > 0."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields


def require_positive(owner: str, **values: float) -> None:
    """Raise ``ValueError`` unless every value is a finite number > 0.

    Parameters
    ----------
    owner : str
        Name of the dataclass, used in the message.
    **values : float
        Field name -> value.

    Raises
    ------
    ValueError
        Naming the first offending field and value.
    """
    for name, value in values.items():
        try:
            ok = math.isfinite(float(value)) and float(value) > 0.0
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(
                f"{owner}.{name} must be a finite number > 0, got {value!r}; "
                f"pass a positive value (in the unit given by the field name)."
            )


@dataclass(frozen=True)
class PositiveParams:
    """Base of the frozen parameter dataclasses whose fields are all positive physical values.

    Raises
    ------
    ValueError
        On construction, naming the first field (in declaration order) that is not a finite
        number > 0.
    """

    def __post_init__(self) -> None:
        require_positive(type(self).__name__,
                         **{f.name: getattr(self, f.name) for f in fields(self)})
