"""Dense QP solvers behind one interface, one thin adapter per backend, and a registry.

Every solver object solves the box-form dense QP ``min 1/2 x^T H x + g^T x`` subject to
``l <= C x <= u`` (:mod:`~safe_deepc_gym.control.qp.base`), is built once and then updated and
solved every step (``update(g=..., l=..., u=..., H=..., C=...)``, ``solve() -> QPSolution``,
``reset_warm_start()``).

Modules
-------
:mod:`~safe_deepc_gym.control.qp.base`
    :class:`QPSolution`, :class:`QPError`, :data:`INF`, data validation, the shared base and
    the KKT residuals.
:mod:`~safe_deepc_gym.control.qp.proxqp`
    :class:`PersistentDenseQP`: ProxQP, persistent and warm-started (``"proxsuite"``).
:mod:`~safe_deepc_gym.control.qp.certified`
    The independent KKT check and the counted ProxQP fallback of the two solvers below.
:mod:`~safe_deepc_gym.control.qp.active_set`
    :class:`ActiveSetDenseQP`: Goldfarb-Idnani dual active set in numpy (``"active_set"``).
:mod:`~safe_deepc_gym.control.qp.daqp`
    :class:`DaqpDenseQP`: the DAQP dual active-set solver (``"daqp"``).
:mod:`~safe_deepc_gym.control.qp.qpsolvers_slow`
    :class:`QpsolversQP`: any :mod:`qpsolvers` backend, rebuilt per solve (``"qpsolvers"``).

:data:`SOLVERS` maps the names :func:`make_dense_qp` accepts to the classes; in addition
``"qpsolvers:<backend>"`` (and, as before, a bare qpsolvers backend name such as
``"clarabel"``) selects :class:`QpsolversQP` with that backend.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

from numpy.typing import ArrayLike

from safe_deepc_gym.control.qp.active_set import ActiveSetDenseQP
from safe_deepc_gym.control.qp.base import INF, QPError, QPSolution, primal_residual
from safe_deepc_gym.control.qp.daqp import DaqpDenseQP
from safe_deepc_gym.control.qp.proxqp import PersistentDenseQP
from safe_deepc_gym.control.qp.qpsolvers_slow import QpsolversQP

__all__ = [
    "INF",
    "SOLVERS",
    "ActiveSetDenseQP",
    "DaqpDenseQP",
    "DenseQP",
    "PersistentDenseQP",
    "QPError",
    "QPSolution",
    "QpsolversQP",
    "make_dense_qp",
    "primal_residual",
]

#: Any solver object :func:`make_dense_qp` returns.
DenseQP = PersistentDenseQP | ActiveSetDenseQP | DaqpDenseQP | QpsolversQP

#: Solver name -> class, called as ``cls(H, C, l, u, g, **options)``.
SOLVERS: dict[str, Callable[..., DenseQP]] = {
    "proxsuite": PersistentDenseQP,
    "daqp": DaqpDenseQP,
    "active_set": ActiveSetDenseQP,
    "qpsolvers": QpsolversQP,
}

_QPSOLVERS_PREFIX = "qpsolvers:"


def _qpsolvers_backends() -> list[str]:
    import qpsolvers

    return list(qpsolvers.available_solvers)


def _factory(solver: str) -> Callable[..., DenseQP]:
    """The constructor registered for ``solver`` (see :func:`make_dense_qp`)."""
    cls = SOLVERS.get(solver)
    if cls is not None:
        return cls
    backend = solver[len(_QPSOLVERS_PREFIX):] if solver.startswith(_QPSOLVERS_PREFIX) else ""
    if backend or solver in _qpsolvers_backends():
        return functools.partial(QpsolversQP, solver=backend or solver)
    raise QPError(
        f"unknown QP solver {solver!r}; known solvers: {sorted(SOLVERS)}, or "
        f"'qpsolvers:<backend>' with <backend> one of {_qpsolvers_backends()}"
    )


def make_dense_qp(H: ArrayLike, C: ArrayLike, l: ArrayLike, u: ArrayLike,  # noqa: N803, E741
                  g: ArrayLike | None = None, *, solver: str = "daqp",
                  **options: Any) -> DenseQP:
    """Create the solver object for ``solver``.

    Parameters
    ----------
    H, C, l, u, g
        QP data in box form.
    solver : str
        A name in :data:`SOLVERS`: ``"daqp"`` (:class:`DaqpDenseQP`: persistent DAQP model,
        warm-started, certified, ProxQP fallback; the default, as in the tracker and the
        safety filter), ``"proxsuite"`` (persistent, warm-started ProxQP),
        ``"active_set"`` (:class:`ActiveSetDenseQP`: warm-started dual active set, certified,
        ProxQP fallback) or ``"qpsolvers"`` (:class:`QpsolversQP`, Clarabel); or
        ``"qpsolvers:<backend>"`` or a bare :mod:`qpsolvers` backend name (slow path with that
        backend).
    **options
        Solver settings of the chosen solver (``eps_abs``, ``max_iter``, ... for ProxQP; those
        of the solver's class otherwise).

    Returns
    -------
    PersistentDenseQP, ActiveSetDenseQP, DaqpDenseQP or QpsolversQP

    Raises
    ------
    QPError
        Unknown ``solver`` (the message lists the known ones) or invalid data.
    """
    return _factory(solver)(H, C, l, u, g, **options)
