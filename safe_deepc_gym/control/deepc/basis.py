"""What the parametrisations read from a behavioural model: its factorised data basis.

:class:`~safe_deepc_gym.control.deepc.model.BehavioralModel` satisfies this protocol; the
reduced (``reduction``) and least-squares (``least_squares``) parametrisations are written
against it, so that they do not import the model that calls them.
"""

from __future__ import annotations

from typing import Protocol

from safe_deepc_gym._typing import FloatArray

__all__ = ["DataBasis"]


class DataBasis(Protocol):
    """Horizons, sizes and the factor ``L = U_r S_r`` of the normalised Hankel data."""

    T_ini: int
    N: int
    n_u: int
    n_y: int
    rank_rtol: float

    @property
    def row_scale(self) -> FloatArray:
        """Per-row scale of ``[U_p; Y_p; U_f; Y_f]``."""
        ...

    @property
    def block_slices(self) -> dict[str, slice]:
        """Rows of the blocks ``"up" | "yp" | "uf" | "yf"``."""
        ...

    @property
    def data_basis(self) -> FloatArray | None:
        """``V_r`` (``g = V_r gamma``), or ``None``."""
        ...

    def L_block(self, name: str) -> FloatArray:  # noqa: N802
        """Block ``name`` of ``L`` (normalised units)."""
        ...
