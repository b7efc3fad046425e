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
#: The native float64 dtype, a singleton: ``a.dtype is F64`` tests it without a comparison.
F64 = np.dtype(np.float64)

__all__ = ["F64", "BoolArray", "FloatArray", "IntArray"]
