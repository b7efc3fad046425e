"""Array aliases shared by every room of the package (one definition, imported everywhere)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: A float64 array of any shape (positions in m, inputs in the env's units).
FloatArray = NDArray[np.float64]
#: A boolean array (membership masks).
BoolArray = NDArray[np.bool_]
#: An integer index array.
IntArray = NDArray[np.intp]

__all__ = ["BoolArray", "FloatArray", "IntArray"]
