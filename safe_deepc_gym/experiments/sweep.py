"""Sweeps: run a grid of cells as tasks (on Ray, a process pool or serially) and gather them.

A *cell* is one point of a grid, a frozen dataclass (:class:`Cell` for the usual
``(env, scene, seed, noise, arm)`` grids, or any dataclass of the caller's); a *task* is a
picklable callable ``cell -> dict`` (a top-level function, or a :func:`functools.partial` of one
binding the study's configuration). :func:`run_sweep` runs the task on every cell and returns a
:class:`SweepResult` whose rows are in the order of the cells whatever the backend and the
completion order; before each cell, the global :mod:`random` and :mod:`numpy.random`
generators are seeded from the cell alone (:func:`cell_seed`), so a task that draws from them
gives the same row on every backend (torch's generator is the task's to seed, as SB3's
``seed=`` does). A cell whose task raises
becomes a row with the exception's type and message (counted in :attr:`SweepResult.n_failures`);
the sweep goes on.

Backends (:data:`BACKENDS`): ``"ray"`` (a local ``ray.init()`` with ``num_cpus`` CPUs, or the
cluster at ``address``), ``"process"`` (a local process pool of ``num_cpus`` workers),
``"serial"`` (in this process), ``"auto"`` (Ray when it is installed, else the process pool with
one note on how to install the ``ray`` extra; serial for one worker; the process pool, with a
warning, if a local Ray fails to start). Results are equal on all of
them (tested).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .sweep_backends import BACKENDS, cell_json, cell_seed, resolve_backend, run_cells

__all__ = ["BACKENDS", "Cell", "SweepResult", "cell_json", "cell_seed", "run_sweep",
           "write_parquet"]


@dataclass(frozen=True)
class Cell:
    """One cell of an ``(env, scene, seed, noise, arm)`` grid.

    Parameters
    ----------
    env_id : str
        A registered env id, or the name a study gives its envs (e.g. the Monte Carlo's
        ``"quadcopter-linear"``).
    scene : str
        The scene's name in the study (e.g. ``"named"``, ``"random_3"``, ``"two_obstacles"``).
    seed : int
        The seed of everything random in the cell.
    noise : float
        Measurement noise std (m).
    arm : str
        The agent, policy or arm of the study.
    """

    env_id: str
    scene: str
    seed: int
    noise: float
    arm: str

    def __post_init__(self) -> None:
        for name in ("env_id", "scene", "arm"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                raise ValueError(f"Cell.{name} must be a non-empty str, got "
                                 f"{getattr(self, name)!r}")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0:
            raise ValueError(f"Cell.seed must be an int >= 0, got {self.seed!r}")
        if not (isinstance(self.noise, (int, float)) and math.isfinite(self.noise)
                and self.noise >= 0.0):
            raise ValueError(f"Cell.noise must be a finite float >= 0, got {self.noise!r}")


@dataclass(frozen=True)
class SweepResult:
    """The rows of a sweep, in the order of its cells.

    Each row is ``{"index", "cell", "result", "error"}``: ``result`` the task's dict (after a
    JSON round trip; ``None`` when it failed), ``error`` ``None`` or ``{"type", "message"}``.
    Timing is kept apart (:attr:`cell_seconds`, :attr:`wall_s`) so that rows compare equal
    across backends.
    """

    cells: tuple[Any, ...]
    rows: tuple[dict[str, Any], ...]
    backend: str
    cell_seconds: tuple[float, ...]
    wall_s: float

    @property
    def results(self) -> list[dict[str, Any] | None]:
        """The tasks' results in the order of the cells (``None`` for a failed cell)."""
        return [r["result"] for r in self.rows]

    @property
    def failures(self) -> list[dict[str, Any]]:
        """The rows whose task raised."""
        return [r for r in self.rows if r["error"] is not None]

    @property
    def n_failures(self) -> int:
        """How many cells failed."""
        return len(self.failures)

    def to_json(self) -> dict[str, Any]:
        """``{"backend", "n_cells", "n_failures", "rows", "timing"}`` (JSON-safe)."""
        return {"backend": self.backend, "n_cells": len(self.rows),
                "n_failures": self.n_failures, "rows": list(self.rows),
                "timing": {"wall_s": round(self.wall_s, 3),
                           "cell_s": [round(t, 3) for t in self.cell_seconds]}}

    def write(self, out_dir: str | Path, name: str = "sweep",
              reporter: Callable[[SweepResult, Path], Sequence[Path]] | None = None
              ) -> list[Path]:
        """Write ``<name>.json``, ``<name>.parquet`` (when pyarrow is installed) and the report.

        Parameters
        ----------
        out_dir : str or Path
            Created if missing.
        name : str
            Stem of the JSON and Parquet files.
        reporter : callable, optional
            ``reporter(result, out_dir) -> paths`` writing the study's Markdown table and plots.

        Returns
        -------
        list of Path
            Every file written.
        """
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        jp = out / f"{name}.json"
        jp.write_text(json.dumps(self.to_json(), indent=1, sort_keys=True) + "\n")
        paths = [jp]
        rows = [{"index": r["index"], **r["cell"],
                 "error": None if r["error"] is None else
                 f"{r['error']['type']}: {r['error']['message']}",
                 "result": r["result"]} for r in self.rows]
        pq = write_parquet(rows, out / f"{name}.parquet")
        if pq is not None:
            paths.append(pq)
        if reporter is not None:
            paths += list(reporter(self, out))
        return paths


def write_parquet(records: Sequence[dict[str, Any]], path: str | Path) -> Path | None:
    """Write flat records as Parquet when :mod:`pyarrow` is installed (else return ``None``).

    Nested values (dicts, lists) are stored as JSON strings, so every column has one type.
    """
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return None
    flat = [{k: json.dumps(v, sort_keys=True) if isinstance(v, (dict, list, tuple)) else v
             for k, v in r.items()} for r in records]
    keys = list(dict.fromkeys(k for r in flat for k in r))  # every record's keys, in order
    columns = {}
    for k in keys:
        col = [r.get(k) for r in flat]
        try:
            columns[k] = pa.array(col)
        except (pa.ArrowInvalid, pa.ArrowTypeError):  # mixed types: store the column as JSON
            columns[k] = pa.array([None if v is None else json.dumps(v) for v in col])
    pq.write_table(pa.table(columns), str(path))
    return Path(path)


def run_sweep(task: Callable[[Any], dict[str, Any]], cells: Sequence[Any], *,
              backend: str = "auto", address: str | None = None, num_cpus: int | None = None,
              progress: bool = True) -> SweepResult:
    """Run ``task`` on every cell and gather the rows in the order of ``cells``.

    Parameters
    ----------
    task : callable
        ``cell -> dict`` of JSON-safe values (numpy scalars and arrays are converted); picklable
        for the ``"process"`` and ``"ray"`` backends (a top-level function or a
        :func:`functools.partial` of one) and importable by Ray's workers (a function of an
        installed module, or of the ``__main__`` script).
    cells : sequence of dataclass instances
        The grid (e.g. :class:`Cell`), in the order of the returned rows.
    backend : {"auto", "ray", "process", "serial"}
        See the module docstring.
    address : str, optional
        An existing Ray cluster (``"auto"`` or ``"HOST:PORT"``); implies ``backend="ray"`` under
        ``"auto"``. Without it, Ray starts (and afterwards stops) a local instance, unless one is
        already running in this process (then it is used and left running).
    num_cpus : int, optional
        CPUs of the local Ray instance, or workers of the process pool (default: all cores).
    progress : bool
        Show a progress bar (tqdm, on stderr).

    Returns
    -------
    SweepResult

    Raises
    ------
    ValueError
        An unknown backend, a bad ``num_cpus``, or ``address`` with a non-Ray backend.
    TypeError
        A ``task`` that is not callable, a cell that is not a dataclass instance, or a task that
        cannot be pickled for a process pool.
    ImportError
        ``backend="ray"`` (or an ``address``) without Ray installed (the message says how to
        install the ``ray`` extra).
    """
    if not callable(task):
        raise TypeError(f"task must be a callable cell -> dict, got {task!r}")
    cells = tuple(cells)
    for c in cells:
        cell_json(c)  # raises TypeError early for a non-dataclass cell
    if num_cpus is not None and (not isinstance(num_cpus, int) or isinstance(num_cpus, bool)
                                 or num_cpus < 1):
        raise ValueError(f"num_cpus must be an int >= 1 or None, got {num_cpus!r}")
    chosen = resolve_backend(backend, address=address, num_cpus=num_cpus, n_cells=len(cells))
    outs, wall, chosen = run_cells(chosen, task, cells, address=address, num_cpus=num_cpus,
                                   progress=progress,
                                   fallback=backend == "auto" and address is None)
    rows = tuple({"index": i, "cell": cell_json(c), "result": res, "error": err}
                 for i, (c, (res, err, _)) in enumerate(zip(cells, outs, strict=True)))
    return SweepResult(cells=cells, rows=rows, backend=chosen,
                       cell_seconds=tuple(float(t) for _, _, t in outs), wall_s=wall)
