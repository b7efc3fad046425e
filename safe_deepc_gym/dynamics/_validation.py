"""Small validation helpers shared by the parameter dataclasses."""

from __future__ import annotations

import math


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
