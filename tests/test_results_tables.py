"""The docs' table renderers of ``bench_filter.py`` results (``docs/_ext/results_tables.py``)."""

from __future__ import annotations

import json
import runpy
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

pytest.importorskip("sphinx")  # the docs extra
DOCS = Path(__file__).resolve().parents[1] / "docs"


def _tables() -> SimpleNamespace:
    return SimpleNamespace(**runpy.run_path(str(DOCS / "_ext" / "results_tables.py")))


def _agent(k: float) -> dict[str, Any]:
    ms = {"median_ms": k, "p95_ms": 2 * k, "p99_ms": 3 * k, "count": 5}
    return {"unfiltered_step_cost_steps": int(k), "filtered_step_cost_steps": 0,
            "filter_time": ms, "overhead_median_ms": k, "overhead": ms, "filter_step": ms,
            "env_step": ms, "filter_stats": {"certified": int(k), "solved": 7}}


def test_variants_without_an_env_id_and_agents_not_run_are_skipped_in_the_agent_order() -> None:
    t = _tables()
    variants = {"settings": {"seeds": 3}, "T": 4,
                "a": {"env_id": "E-v0", "T_data": 300, "margin_m": 0.01,
                      "adversarial": _agent(3.0), "goal": _agent(1.0)},
                "b": {"env_id": "E-v0", "T_data": 200, "margin_m": 0.0, "random": _agent(2.0)}}
    head, rows = t.filter_bench(variants)
    assert len(head) == len(rows[0]) == 8
    assert [(r[0], r[3]) for r in rows] == [("a", "goal"), ("a", "adversarial"), ("b", "random")]
    assert rows[0][:5] == ["a", 300, 0.01, "goal", 1] and rows[0][6] == "1.000 / 2.000"
    head, rows = t.filter_overhead({"step_overhead": variants})
    assert len(head) == len(rows[0]) == 7
    assert [(r[0], r[1]) for r in rows] == [("a", "goal"), ("a", "adversarial"), ("b", "random")]
    assert rows[0][2] == "1.000 / 2.000 / 3.000" and rows[-1][5] == "2 / 7"
    assert rows[0][6] == "-"  # a result without the scaled figures
    assert t.filter_overhead({}) == (head, [])


@pytest.mark.parametrize(("kind", "name"), [("filter_bench", "bench_filter.json"),
                                            ("filter_overhead", "bench_filter_overhead.json")])
def test_the_stored_results_render_one_row_per_variant_and_agent(kind: str, name: str) -> None:
    data = json.loads((DOCS / "results" / name).read_text())
    head, rows = getattr(_tables(), kind)(data)
    runs = data.get("step_overhead", data)
    n = sum(a in v for v in runs.values() if isinstance(v, dict) and "env_id" in v
            for a in ("goal", "random", "adversarial"))
    assert n > 0 and len(rows) == n and all(len(r) == len(head) for r in rows)


def test_the_scaled_columns_show_the_stored_scaled_figures() -> None:
    t = _tables()
    a = _agent(1.0) | {"scaled_median_ms": 0.0251, "scaled_p99_ms": 0.1}
    _, rows = t.filter_overhead({"step_overhead": {"a": {"env_id": "E-v0", "goal": a}}})
    assert rows[0][6] == "0.025 / 0.100"
    data = json.loads((DOCS / "results" / "bench_online_predict.json").read_text())
    head, rows = t.predict(data)
    assert rows and all(len(r) == len(head) for r in rows)
    sc = data["predict"]["mecanum"]["scaled"]
    assert rows[0][-1] == f"{sc['predict_median_ms']:.3f} / {sc['predict_p99_ms']:.3f}"


def test_planning_shapes_render_one_row_per_scene_and_shape_with_the_scaled_time() -> None:
    ok = {"time_total_s": 0.02, "per_set_s": 0.001, "sets_before": 9, "sets_after": 4,
          "verify_ok": True, "min_clearance_minus_dmin": 0.0}
    data = {"summary": {"scale_to_quiet_machine": 0.5},
            "scenes": [{"scene": "s", "dim": 2, "rotated": False,
                        "shapes": {"box": ok, "iris": {"error": "no"}}}]}
    head, rows = _tables().planning_shapes(data)
    assert len(rows) == 2 and all(len(r) == len(head) for r in rows)
    assert rows[0][3:8] == ["box", 20.0, 10.0, 1.0, "9 / 4"] and rows[1][8] == "no"
    data["scenes"][0]["yardstick_s"] = 0.052  # sampled during the scene: 13 / 52 = 0.25
    _, rows = _tables().planning_shapes(data)
    assert rows[0][4:6] == [20.0, 5.0]
    stored = json.loads((DOCS / "results" / "bench_planning.json").read_text())
    head, rows = _tables().planning_shapes(stored)
    assert len(rows) == sum(len(s["shapes"]) for s in stored["scenes"]) > 0
