"""One command for the whole reproduction: every run, every figure, the record and the page.

:func:`reproduce_all` runs Table 1 (:func:`~.table1.run_table1`) and its variants
(:func:`~.table1.table1_variants`), Algorithm 4 on the paper's other scenes
(:func:`~.scenes.run_scene_alg4`), draws the figures (:mod:`~.plots`), writes the JSON record
``repro_results.json`` (results, settings, machine, wall time) and renders
``docs/reproduction.md`` (:func:`~.report.render_document`).
"""

from __future__ import annotations

import json
import platform
import time
from pathlib import Path
from typing import Any

from ..._threads import limit_blas_threads
from .plots import plot_fig11, plot_fig12, plot_sets_before_after, plot_tracking
from .report import bar_check, render_document
from .scenes import SceneRun, run_scene_alg4
from .table1 import run_table1, table1_variants

__all__ = ["reproduce_all"]


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    from importlib.metadata import PackageNotFoundError, version

    for mod in ("numpy", "scipy", "proxsuite", "daqp", "highspy", "gymnasium", "matplotlib"):
        try:
            out[mod] = version(mod)
        except PackageNotFoundError:  # pragma: no cover - optional
            out[mod] = "not installed"
    return out


def _cpu() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def reproduce_all(
    *,
    doc_path: str | Path = "docs/reproduction.md",
    fig_dir: str | Path = "docs/figures",
    seed: int = 0,
    scenes: tuple[str, ...] = ("quadcopter_walls", "six_obstacles"),
    command: str = "python scripts/reproduce_paper.py",
) -> dict[str, Any]:
    """Run Table 1 and the scene runs; write the figures, a JSON record and the markdown doc.

    Parameters
    ----------
    doc_path : path
        The markdown file written (``docs/reproduction.md``).
    fig_dir : path
        Directory of the ``repro_*`` figures and ``repro_results.json``.
    seed : int
        Seed of every run.
    scenes : tuple of str
        Scene runs of Algorithm 4 besides Table 1.
    command : str
        The command quoted in the document.

    Returns
    -------
    dict
        The JSON record (also written to ``fig_dir/repro_results.json``).
    """
    with limit_blas_threads(1):  # for this call only: the caller's thread counts come back
        return _reproduce(Path(doc_path), Path(fig_dir), seed, scenes, command)


def _reproduce(doc_path: Path, fig_dir: Path, seed: int, scenes: tuple[str, ...],
               command: str) -> dict[str, Any]:
    """:func:`reproduce_all` (one BLAS thread)."""
    t_start = time.perf_counter()
    table = run_table1(seed=seed)
    variants = table1_variants(seed=seed)
    figs = {
        "fig11": plot_fig11(table, fig_dir / "repro_fig11_trajectories.png"),
        "fig12": plot_fig12(table, fig_dir / "repro_fig12_clearance.png"),
    }
    sruns: list[SceneRun] = []
    failures: dict[str, str] = {}
    for name in scenes:
        try:
            sruns.append(run_scene_alg4(name, seed=seed))
        except Exception as e:  # noqa: BLE001 - a failed scene run is reported, not hidden
            failures[name] = f"{type(e).__name__}: {e}"
    fig_nos = {"quadcopter_walls": ("9", "10"), "six_obstacles": ("6", "7")}
    for s in sruns:
        a, b = fig_nos.get(s.scene_name, ("?", "?"))
        p = plot_sets_before_after(s, fig_dir / f"repro_fig{a}_{s.scene_name}_sets.png", a)
        if p is not None:
            figs[f"fig{a}"] = p
        figs[f"fig{b}"] = plot_tracking(s, fig_dir / f"repro_fig{b}_{s.scene_name}_tracking.png",
                                        b)
    record = {
        "seed": seed,
        "table1": table.rows(),
        "table1_settings": table.settings,
        "table1_variants": variants,
        "data_collection_s": round(table.data_collection_s, 4),
        "scenes": [s.summary() for s in sruns],
        "scene_failures": failures,
        "bar": [{"criterion": c, "met": bool(ok), "measured": m} for c, ok, m in
                bar_check(table)],
        "machine": {"cpu": _cpu(), **_versions()},
        "wall_time_s": round(time.perf_counter() - t_start, 2),
    }
    fig_dir.mkdir(parents=True, exist_ok=True)
    (fig_dir / "repro_results.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
    doc_path.parent.mkdir(parents=True, exist_ok=True)
    doc_path.write_text(render_document(table, sruns, figs, record, doc_path, command))
    return record
