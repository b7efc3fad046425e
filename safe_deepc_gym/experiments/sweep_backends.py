"""The executors of :func:`~safe_deepc_gym.experiments.sweep.run_sweep`: serial, process, Ray.

Every backend runs :func:`run_one` on each cell (in the worker): it seeds the global generators
from the cell (:func:`cell_seed`), calls the task, converts its dict to JSON-safe values, and
turns an exception into an error record. The executors only differ in where that happens; they
put the outcomes back in the order of the cells.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import importlib.util
import json
import logging
import multiprocessing as mp
import os
import pickle
import random
import sys
import time
import zlib
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["BACKENDS", "INSTALL_RAY", "cell_json", "cell_seed", "resolve_backend", "run_cells",
           "run_one"]

log = logging.getLogger(__name__)

BACKENDS = ("auto", "ray", "process", "serial")
INSTALL_RAY = "pip install 'safe_deepc_gym[ray]'"

#: one outcome per cell: (result or None, error or None, seconds)
Outcome = tuple[dict[str, Any] | None, dict[str, str] | None, float]

_noted: list[bool] = []


def cell_json(cell: Any) -> dict[str, Any]:
    """The cell's fields as a JSON-safe dict (values JSON cannot hold become their ``repr``)."""
    if not dataclasses.is_dataclass(cell) or isinstance(cell, type):
        raise TypeError(f"a cell must be a dataclass instance, got {type(cell).__name__}: "
                        f"{cell!r}")
    out: dict[str, Any] = json.loads(json.dumps(dataclasses.asdict(cell), default=repr,
                                                sort_keys=True))
    return out


def cell_seed(cell: Any) -> int:
    """A 32-bit seed made from the cell's fields only (CRC-32 of their sorted JSON)."""
    return zlib.crc32(json.dumps(cell_json(cell), sort_keys=True).encode())


def _to_json(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON-safe: {value!r}")


def run_one(task: Callable[[Any], dict[str, Any]], cell: Any) -> Outcome:
    """Seed from the cell, run the task, return ``(result, error, seconds)``; never raises."""
    seed = cell_seed(cell)
    random.seed(seed)
    np.random.seed(seed)  # noqa: NPY002 - the legacy global generator, for tasks that use it
    t0 = time.perf_counter()
    try:
        res = task(cell)
        if not isinstance(res, dict):
            raise TypeError(f"the task returned {type(res).__name__}, expected a dict of "
                            f"JSON-safe values")
        out = json.loads(json.dumps(res, default=_to_json))
        return out, None, time.perf_counter() - t0
    except Exception as e:  # noqa: BLE001 - a failed cell is recorded, the sweep goes on
        return None, _error(e), time.perf_counter() - t0


def _error(e: BaseException) -> dict[str, str]:
    return {"type": type(e).__name__, "message": str(e)}


def _has_ray() -> bool:
    try:
        return importlib.util.find_spec("ray") is not None
    except ValueError:  # ray in sys.modules without a spec (e.g. a stub)
        return "ray" in sys.modules


def _workers(num_cpus: int | None) -> int:
    return int(num_cpus) if num_cpus is not None else max(1, os.cpu_count() or 1)


def resolve_backend(backend: str, *, address: str | None, num_cpus: int | None,
                    n_cells: int) -> str:
    """The backend that runs: ``backend`` itself, or what ``"auto"`` picks (see the module)."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
    if address is not None and backend not in ("auto", "ray"):
        raise ValueError(f"address={address!r} names a Ray cluster: use backend='ray' or "
                         f"'auto', not {backend!r}")
    if backend == "ray" or (backend == "auto" and address is not None):
        if not _has_ray():
            raise ImportError(f"the 'ray' backend needs Ray: {INSTALL_RAY}")
        return "ray"
    if backend != "auto":
        return backend
    if _workers(num_cpus) == 1 or n_cells <= 1:
        return "serial"
    if _has_ray():
        return "ray"
    if not _noted:
        _noted.append(True)
        log.warning("Ray is not installed: running the sweep on a local process pool of %d "
                    "workers (same results). For Ray (and clusters, --address): %s",
                    _workers(num_cpus), INSTALL_RAY)
    return "process"


def run_cells(backend: str, task: Callable[[Any], dict[str, Any]], cells: Sequence[Any], *,
              address: str | None, num_cpus: int | None, progress: bool,
              fallback: bool = False) -> tuple[list[Outcome], float, str]:
    """Run every cell on ``backend``; returns the outcomes in order, wall time, backend used.

    With ``fallback`` (``"auto"`` chose Ray), a local Ray that fails to start (e.g. its 30 s
    start-up limit on an overloaded machine) is replaced by the process pool, with a warning.
    """
    t0 = time.perf_counter()
    if backend == "ray":
        try:
            ray, started = _start_ray(address, num_cpus)
        except Exception as e:  # noqa: BLE001 - any start-up failure: say it, then fall back
            if not fallback:
                raise
            log.warning("a local Ray did not start (%s: %s): running the sweep on a local "
                        "process pool instead (same results)", type(e).__name__, e)
            backend = "process"
        else:
            try:
                with _Bar(len(cells), backend, progress) as bar:
                    outs = _run_ray(ray, task, cells, bar)
            finally:
                if started:
                    ray.shutdown()
            return outs, time.perf_counter() - t0, backend
    with _Bar(len(cells), backend, progress) as bar:
        outs = (_run_serial(task, cells, bar) if backend == "serial" else
                _run_process(task, cells, _workers(num_cpus), bar))
    return outs, time.perf_counter() - t0, backend


def _run_serial(task: Callable[[Any], dict[str, Any]], cells: Sequence[Any],
                bar: _Bar) -> list[Outcome]:
    state = random.getstate(), np.random.get_state()  # noqa: NPY002
    outs = []
    try:
        for c in cells:
            outs.append(run_one(task, c))
            bar.done(outs[-1])
    finally:  # the caller's global generators are as they were
        random.setstate(state[0])
        np.random.set_state(state[1])  # noqa: NPY002
    return outs


def _run_process(task: Callable[[Any], dict[str, Any]], cells: Sequence[Any], workers: int,
                 bar: _Bar) -> list[Outcome]:
    try:
        pickle.dumps(task)
    except Exception as e:  # noqa: BLE001 - any pickling error: say what to do
        raise TypeError(f"the 'process' backend needs a picklable task (a top-level function "
                        f"or a functools.partial of one), got {task!r}: {e}") from e
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    outs: list[Outcome | None] = [None] * len(cells)
    with cf.ProcessPoolExecutor(max_workers=min(workers, max(1, len(cells))),
                                mp_context=ctx) as pool:
        futs = {pool.submit(run_one, task, c): i for i, c in enumerate(cells)}
        for fut in cf.as_completed(futs):
            i = futs[fut]
            try:
                outs[i] = fut.result()
            except Exception as e:  # noqa: BLE001 - a crashed worker: the cell failed
                outs[i] = (None, _error(e), 0.0)
            bar.done(outs[i])
    return [o for o in outs if o is not None]


def _start_ray(address: str | None, num_cpus: int | None) -> tuple[Any, bool]:
    """Ray, and whether it was initialised here (else this process already ran it).

    A local start that fails is tried once more (on a loaded machine Ray's raylet can miss its
    30 s start-up limit); a failure to join ``address`` is raised at once.
    """
    import ray

    if ray.is_initialized():
        return ray, False
    kw: dict[str, Any] = {"address": address} if address is not None else {"num_cpus": num_cpus}
    opts: dict[str, Any] = dict(include_dashboard=False, log_to_driver=False,
                                logging_level=logging.WARNING)
    try:
        ray.init(**kw, **opts)
    except Exception as e:
        if ray.is_initialized():
            ray.shutdown()
        if address is not None:
            raise
        log.warning("a local Ray did not start (%s: %s): trying once more", type(e).__name__, e)
        ray.init(**kw, **opts)  # a second failure is raised
    return ray, True


def _run_ray(ray: Any, task: Callable[[Any], dict[str, Any]], cells: Sequence[Any],
             bar: _Bar) -> list[Outcome]:
    remote = ray.remote(num_cpus=1)(run_one)
    task_ref = ray.put(task)
    refs = [remote.remote(task_ref, c) for c in cells]
    index = {ref: i for i, ref in enumerate(refs)}
    outs: list[Outcome | None] = [None] * len(cells)
    pending = list(refs)
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            i = index[ref]
            try:
                outs[i] = ray.get(ref)
            except Exception as e:  # noqa: BLE001 - a crashed worker: the cell failed
                outs[i] = (None, _error(e), 0.0)
            bar.done(outs[i])
    return [o for o in outs if o is not None]


class _Bar:
    """tqdm over the cells (failures in the postfix), or log lines when tqdm is missing."""

    def __init__(self, total: int, backend: str, enabled: bool) -> None:
        self.total, self.n, self.failed, self.enabled = total, 0, 0, enabled
        self.bar: Any = None
        if enabled:
            try:
                from tqdm.auto import tqdm
            except ImportError:
                return
            self.bar = tqdm(total=total, desc=f"sweep ({backend})", unit="cell",
                            file=sys.stderr, dynamic_ncols=True)

    def done(self, out: Outcome | None) -> None:
        self.n += 1
        self.failed += int(out is None or out[1] is not None)
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
        elif self.enabled:
            log.info("sweep: %d/%d cells done (%d failed)", self.n, self.total, self.failed)

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.close()
