"""Sweeps: equal rows on the serial, process and Ray backends; failures recorded; the fallback."""

from __future__ import annotations

import importlib.util
import json
import logging
import random
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from safe_deepc_gym.experiments import sweep_backends
from safe_deepc_gym.experiments.sweep import Cell, SweepResult, cell_seed, run_sweep

CELLS = [Cell("SafeDeePC-Workspace2D-v0", "named", s, n, arm)
         for arm in ("goal", "bad") for s in (0, 1) for n in (0.0, 0.005)]


def _noisy_task(cell: Cell) -> dict:
    """Draws from the global generators (seeded by the sweep) and fails on the 'bad' arm."""
    if cell.arm == "bad":
        raise ValueError(f"bad cell with seed {cell.seed}")
    return {"np": float(np.random.rand()), "py": random.random(), "seed": cell.seed,  # noqa: NPY002
            "vec": np.arange(cell.seed + 2) * cell.noise, "n": np.int64(7)}


def _dumps(res: SweepResult) -> str:
    return json.dumps(res.rows, sort_keys=True)


def _check_rows(res: SweepResult, cells: list[Cell]) -> None:
    assert [r["index"] for r in res.rows] == list(range(len(cells)))
    assert [r["cell"]["seed"] for r in res.rows] == [c.seed for c in cells]
    assert res.n_failures == sum(c.arm == "bad" for c in cells)
    for c, r in zip(cells, res.rows, strict=True):
        if c.arm == "bad":
            assert r["result"] is None
            assert r["error"] == {"type": "ValueError", "message": f"bad cell with seed {c.seed}"}
        else:
            assert r["error"] is None and r["result"]["n"] == 7
            assert r["result"]["vec"] == (np.arange(c.seed + 2) * c.noise).tolist()


# ------------------------------------------------------------------ no Ray (before it starts)
def test_serial_rows_in_order_failures_recorded_and_seeded_per_cell() -> None:
    state = np.random.get_state()  # noqa: NPY002
    res = run_sweep(_noisy_task, CELLS, backend="serial", progress=False)
    _check_rows(res, CELLS)
    assert np.array_equal(np.random.get_state()[1], state[1])  # noqa: NPY002 - restored
    # a draw depends on its cell alone, not on the cells before it
    rev = run_sweep(_noisy_task, CELLS[::-1], backend="serial", progress=False)
    assert [r["result"] for r in rev.rows[::-1]] == res.results
    draws = [r["np"] for r in res.results if r is not None]
    assert len(set(draws)) == len(draws)
    assert len(res.cell_seconds) == len(CELLS) and res.backend == "serial"


def test_auto_without_ray_runs_on_a_process_pool_with_one_note(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    monkeypatch.setattr(sweep_backends, "_noted", [])
    with caplog.at_level(logging.WARNING, logger=sweep_backends.__name__):
        first = run_sweep(_noisy_task, CELLS, backend="auto", num_cpus=2, progress=False)
        second = run_sweep(_noisy_task, CELLS, backend="auto", num_cpus=2, progress=False)
    notes = [r.getMessage() for r in caplog.records]
    assert len(notes) == 1 and "pip install 'safe_deepc_gym[ray]'" in notes[0]
    assert first.backend == second.backend == "process"
    serial = run_sweep(_noisy_task, CELLS, backend="serial", progress=False)
    assert _dumps(first) == _dumps(second) == _dumps(serial)
    assert run_sweep(_noisy_task, CELLS[:2], backend="auto", num_cpus=1,
                     progress=False).backend == "serial"
    with pytest.raises(ImportError, match=r"safe_deepc_gym\[ray\]"):
        run_sweep(_noisy_task, CELLS, backend="ray")
    with pytest.raises(ImportError, match="needs Ray"):
        run_sweep(_noisy_task, CELLS, address="auto")


def test_auto_falls_back_when_a_local_ray_does_not_start(
        monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    def no_start(address: object, num_cpus: object) -> None:
        raise RuntimeError("The current node timed out during startup.")

    monkeypatch.setattr(sweep_backends, "_has_ray", lambda: True)
    monkeypatch.setattr(sweep_backends, "_start_ray", no_start)
    with caplog.at_level(logging.WARNING, logger=sweep_backends.__name__):
        res = run_sweep(_noisy_task, CELLS, backend="auto", num_cpus=2, progress=False)
    assert res.backend == "process" and "timed out" in caplog.records[0].getMessage()
    _check_rows(res, CELLS)
    with pytest.raises(RuntimeError, match="timed out"):  # asked for Ray: no silent fallback
        run_sweep(_noisy_task, CELLS, backend="ray", num_cpus=2, progress=False)


@dataclass
class _Plain:
    x: int


def test_bad_input_is_rejected_early() -> None:
    with pytest.raises(ValueError, match="backend must be one of"):
        run_sweep(_noisy_task, CELLS, backend="gpu")
    with pytest.raises(ValueError, match="num_cpus must be"):
        run_sweep(_noisy_task, CELLS, num_cpus=0)
    with pytest.raises(TypeError, match="must be a dataclass instance"):
        run_sweep(_noisy_task, [{"seed": 0}])
    with pytest.raises(ValueError, match="names a Ray cluster"):
        run_sweep(_noisy_task, CELLS, backend="serial", address="auto")
    with pytest.raises(TypeError, match="picklable task"):
        run_sweep(lambda c: {}, CELLS, backend="process", num_cpus=2, progress=False)
    with pytest.raises(ValueError, match="Cell.seed"):
        Cell("e", "s", -1, 0.0, "a")
    with pytest.raises(ValueError, match="Cell.noise"):
        Cell("e", "s", 0, float("nan"), "a")
    # any dataclass is a cell; a task returning a non-dict or non-JSON value is a failed cell
    res = run_sweep(repr, [_Plain(1)], backend="serial", progress=False)
    assert res.rows[0]["error"]["type"] == "TypeError" and "expected a dict" in \
        res.rows[0]["error"]["message"]
    res = run_sweep(lambda c: {"obj": object()}, [_Plain(2)], backend="serial", progress=False)
    assert "not JSON-safe" in res.rows[0]["error"]["message"]
    assert cell_seed(_Plain(1)) == cell_seed(_Plain(1)) != cell_seed(_Plain(2))


def test_write_json_and_the_reporter(tmp_path: Path) -> None:
    res = run_sweep(_noisy_task, CELLS, backend="serial", progress=False)
    seen = []

    def reporter(r: SweepResult, out: Path) -> list[Path]:
        seen.append(r)
        (out / "table.md").write_text(f"{r.n_failures} failed\n")
        return [out / "table.md"]

    paths = res.write(tmp_path / "out", name="grid", reporter=reporter)
    assert seen == [res] and tmp_path / "out" / "table.md" in paths
    data = json.loads((tmp_path / "out" / "grid.json").read_text())
    assert data["n_cells"] == len(CELLS) and data["n_failures"] == 4
    assert data["rows"] == json.loads(json.dumps(list(res.rows)))
    has_pyarrow = importlib.util.find_spec("pyarrow") is not None
    assert ((tmp_path / "out" / "grid.parquet") in paths) == has_pyarrow
    if has_pyarrow:
        import pyarrow.parquet as pq

        table = pq.read_table(tmp_path / "out" / "grid.parquet")
        assert table.num_rows == len(CELLS)
        assert table.column("error").to_pylist()[-1] == "ValueError: bad cell with seed 1"
        assert json.loads(table.column("result").to_pylist()[0]) == res.results[0]


# ------------------------------------------------------------------ on a local Ray
# Under ``pytest -n`` (README: ``--dist loadgroup``) every test of the "ray" group runs on the
# same worker, so one local Ray starts, once: two workers never start Ray concurrently.
ray_group = pytest.mark.xdist_group("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    from ray import cloudpickle

    # the test's tasks travel by value: Ray's workers cannot import this test module
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    sweep_backends._start_ray(None, 2)  # the sweep's own local start (one retry)
    yield ray
    ray.shutdown()
    cloudpickle.unregister_pickle_by_value(sys.modules[__name__])


@ray_group
def test_ray_gives_the_serial_rows(local_ray) -> None:
    serial = run_sweep(_noisy_task, CELLS, backend="serial", progress=False)
    on_ray = run_sweep(_noisy_task, CELLS, backend="ray", num_cpus=2, progress=False)
    assert on_ray.backend == "ray"
    _check_rows(on_ray, CELLS)
    assert _dumps(on_ray) == _dumps(serial)
    assert local_ray.is_initialized()  # a running Ray is used and left running


@ray_group
def test_cli_sweep_on_ray_equals_serial(local_ray, tmp_path: Path) -> None:
    from safe_deepc_gym.cli import main

    outs = {}
    for backend in ("ray", "serial"):
        out = tmp_path / backend
        assert main(["sweep", "monte-carlo", "--quick", "--arms", "shield", "--scenes", "named",
                     "--seeds", "0,1", "--workers", "2", "--backend", backend,
                     "--out", str(out)]) == 0
        outs[backend] = json.loads((out / "monte_carlo.json").read_text())
        assert "safe-deepc sweep monte-carlo --quick" in (out / "monte_carlo.md").read_text()
    ray_res, serial_res = outs["ray"], outs["serial"]
    assert ray_res["timing"]["backend"] == "ray" and serial_res["timing"]["backend"] == "serial"
    assert ray_res["n_runs"] == 2 * 6  # 2 shields (seeds 0, 1) x 3 agents x 2 starts
    assert all(r["exception"] is None and r["steps"] >= 1 for r in ray_res["runs"])

    def strip(d: dict) -> str:
        return json.dumps({k: v for k, v in d.items() if k not in ("timing", "command")} |
                          {"runs": [{k: v for k, v in r.items() if k != "timing"}
                                    for r in d["runs"]],
                           "cells": [{k: v for k, v in c.items() if k != "timing"}
                                     for c in d["cells"]]}, sort_keys=True)

    assert strip(ray_res) == strip(serial_res)
