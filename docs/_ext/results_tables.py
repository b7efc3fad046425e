"""Sphinx extension: the benchmark JSON files rendered as tables at build time.

Usage in a MyST page::

    ```{results-table} results/bench_online.json
    :kind: online
    :command: python scripts/bench_online.py
    ```

The path is relative to the docs source directory. ``kind`` picks the layout:

``monte-carlo``
    the ``cells`` of ``scripts/monte_carlo.py`` (its ``command`` field is shown when no
    ``:command:`` is given);
``online``
    ``scripts/bench_online.py``: per env and formulation, the QP update + solve and the whole
    ``predict`` step (median / p95 ms), the solver's iterations and the QP size;
``predict``
    ``scripts/bench_online.py --predict``: per env, ``DeePCTracker.predict()`` as a user calls
    it and the QP solve inside it (median / p95 / p99 ms), their ratio, the cvxpy step of
    the same run and ``predict()`` scaled to a quiet machine (x 13 ms / the planning
    yardstick of the same run);
``filter``
    ``scripts/bench_filter.py``: per env variant and agent, cost steps without and with the
    filter and the filter's time per step;
``filter-overhead``
    ``scripts/bench_filter.py --overhead``: per noise level and agent, ``SafetyFilter.step()``
    minus the bare env step (median / p95 / p99 ms), also scaled to a quiet machine;
``planning``
    the older ``docs/figures/planning_bench.json``: per scene, planning time, sets before /
    after Algorithm 3, clearance and ``verify()``;
``planning-shapes``
    ``scripts/bench_planning.py``: per scene and set shape, the end-to-end time (median), the
    same time scaled to a quiet machine by the cvxpy yardstick sampled while the scene's plans
    ran (else the run's), the time per
    set, the sets before / after Algorithm 3, ``verify()`` and the clearance margin.

Each table is built from the JSON when the page is read (the file is a dependency of the page:
a new result rebuilds it), so the numbers in the docs are the ones the scripts wrote.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.parsers.rst import directives
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

#: The cvxpy yardstick on a quiet machine (s), as ``scripts/bench_planning.py``'s.
_QUIET_S = 0.013

Row = Sequence[object]


def _fmt(x: object) -> str:
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _ms(d: dict[str, Any]) -> str:
    return f"{d['median_ms']:.3f} / {d['p95_ms']:.3f}"


def monte_carlo(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per Monte Carlo cell (arm, env, noise)."""
    head = ["arm", "env", "noise (m)", "runs", "reach / success", "violation steps (runs)",
            "min clearance - d_min (m)", "cost steps", "fallback steps (%)", "exceptions",
            "ms/step median / p95"]
    rows = []
    for c in data["cells"]:
        timing = c.get("timing") or {}
        ms = (f"{timing['ms_median']:.3g} / {timing['ms_p95']:.3g}"
              if "ms_median" in timing else "")
        rows.append([c["arm"], c["env"], c["noise"], c["runs"],
                     f"{c['successes']}/{c['runs']} ({100 * c['success_rate']:.1f} %)",
                     f"{c['violation_steps']} ({c['violation_runs']})",
                     c["min_clearance_minus_d_min"], c["cost_steps"],
                     f"{c['fallback_steps']} ({100 * c['fallback_rate']:.2f})",
                     c["exceptions"], ms])
    return head, rows


def online(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per env and formulation / solver of ``bench_online.py``."""
    head = ["env", "formulation", "solver", "QP update + solve, ms (median / p95)",
            "predict, ms (median / p95)", "iterations (median)", "variables x constraints",
            "solved / steps"]
    rows = []
    for env in ("mecanum", "quadcopter"):
        block = data.get(env, {})
        for form in ("OPT", "ROPT"):
            for suffix, solver in (("", "proxsuite"), ("_active_set", "active_set"),
                                   ("_daqp", "daqp")):
                r = block.get(form + suffix)
                if r is None:
                    continue
                rows.append([env, form, solver, _ms(r["update_plus_solve"]),
                             _ms(r["total_predict"]), r["iterations_median"],
                             f"{r['n_var']} x {r['n_con']}",
                             f"{r['stats']['solved']} / {r['stats']['steps']}"])
    return head, rows


def _ms3(d: dict[str, Any]) -> str:
    return f"{d['median_ms']:.3f} / {d['p95_ms']:.3f} / {d['p99_ms']:.3f}"


def _scaled(d: dict[str, Any] | None, median: str, p99: str) -> str:
    """``median / p99`` of a record's times scaled by the cvxpy yardstick ("-" if absent)."""
    if not d or median not in d:
        return "-"
    return f"{d[median]:.3f} / {d[p99]:.3f}"


def predict(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per env of the ``predict`` section of ``bench_online.py``."""
    block = data.get("predict", data)
    head = ["env", "T_ini, N", "predict(), ms (median / p95 / p99)",
            "QP solve, ms (median / p95 / p99)", "predict / solve (medians)",
            "cvxpy OSQP, ms (median)", "cvxpy / predict (medians)", "calls",
            "predict() scaled to a quiet machine, ms (median / p99)"]
    rows = []
    for env in ("mecanum", "quadcopter"):
        r = block.get(env)
        if r is None:
            continue
        cv = r.get("cvxpy_OSQP", {})
        ratio = r.get("ratio_predict_median_over_qp_solve_median",
                      r["predict"]["median_ms"] / r["qp_solve"]["median_ms"])
        rows.append([r["env_id"], f"{r['tracker']['T_ini']}, {r['tracker']['N']}",
                     _ms3(r["predict"]), _ms3(r["qp_solve"]), ratio,
                     cv.get("median_ms", "-"),
                     cv.get("ratio_cvxpy_median_over_predict_median", "-"),
                     r["predict"]["count"], _scaled(r.get("scaled"), "predict_median_ms",
                                                    "predict_p99_ms")])
    return head, rows


def filter_overhead(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per noise level and agent of ``bench_filter.py --overhead``."""
    head = ["variant", "agent", "overhead, ms (median / p95 / p99)",
            "filtered step, ms (median)", "env step, ms (median)", "certified / solved",
            "overhead scaled to a quiet machine, ms (median / p99)"]
    rows: list[Row] = []
    for variant, _, agent, a in _variant_agents(data.get("step_overhead", {}),
                                                ("random", "goal", "adversarial")):
        st = a["filter_stats"]
        rows.append([variant, agent, _ms3(a["overhead"]), a["filter_step"]["median_ms"],
                     a["env_step"]["median_ms"], f"{st['certified']} / {st['solved']}",
                     _scaled(a, "scaled_median_ms", "scaled_p99_ms")])
    return head, rows


def filter_bench(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per env variant and agent of ``bench_filter.py``."""
    head = ["variant", "data length T", "margin (m)", "agent", "cost steps unfiltered",
            "cost steps filtered", "filter time, ms (median / p95)", "overhead median (ms)"]
    return head, [[variant, v["T_data"], v["margin_m"], agent, a["unfiltered_step_cost_steps"],
                   a["filtered_step_cost_steps"], _ms(a["filter_time"]), a["overhead_median_ms"]]
                  for variant, v, agent, a in _variant_agents(data, ("goal", "random",
                                                                     "adversarial"))]


def _variant_agents(variants: dict[str, Any], agents: Sequence[str]
                    ) -> Iterator[tuple[str, dict[str, Any], str, dict[str, Any]]]:
    """``(variant, its record, agent, the agent's record)`` of a ``bench_filter.py`` result.

    The variants are the entries with an ``env_id`` (others are run settings); the agents come
    in the order of ``agents``, those a variant did not run are skipped.
    """
    for variant, v in variants.items():
        if not isinstance(v, dict) or "env_id" not in v:
            continue
        for agent in agents:
            a = v.get(agent)
            if a is not None:
                yield variant, v, agent, a


def planning(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per scene of ``bench_planning.py``."""
    head = ["scene", "dim", "obstacles", "rotated", "total (s)", "sets before / after",
            "min clearance (m)", "d_min (m)", "verify()", "cvxpy / ours per set"]
    rows = [[s["scene"], s["dim"], s["n_obstacles"], s["rotated"], s["time_total_s"],
             f"{s['sets_before']} / {s['sets_after']}", s["min_clearance"], s["d_min"],
             s["verify_ok"], s.get("ratio_cvxpy_vs_plan_per_set", "")]
            for s in data["scenes"]]
    return head, rows


def planning_shapes(data: dict[str, Any]) -> tuple[list[str], list[Row]]:
    """One row per scene and set shape of ``bench_planning.py``."""
    scale = data.get("summary", {}).get("scale_to_quiet_machine")
    head = ["scene", "dim", "rotated", "shape", "total (ms)", "total scaled (ms)",
            "per set (ms)", "sets before / after", "verify()", "clearance - d_min (m)"]
    rows: list[Row] = []
    for s in data["scenes"]:
        # the yardstick sampled while the scene's plans ran, else the run's
        sc = _QUIET_S / s["yardstick_s"] if s.get("yardstick_s") else scale
        for shape, r in s["shapes"].items():
            if "error" in r:
                rows.append([s["scene"], s["dim"], s["rotated"], shape, "-", "-", "-", "-",
                             r["error"][:60], "-"])
                continue
            total = 1e3 * r["time_total_s"]
            rows.append([s["scene"], s["dim"], s["rotated"], shape, total,
                         total * sc if sc else "-", 1e3 * r["per_set_s"],
                         f"{r['sets_before']} / {r['sets_after']}", r.get("verify_ok", "-"),
                         r.get("min_clearance_minus_dmin", "-")])
    return head, rows


KINDS: dict[str, Callable[[dict[str, Any]], tuple[list[str], list[Row]]]] = {
    "monte-carlo": monte_carlo,
    "online": online,
    "predict": predict,
    "filter": filter_bench,
    "filter-overhead": filter_overhead,
    "planning": planning,
    "planning-shapes": planning_shapes,
}


def _table(head: list[str], rows: list[Row]) -> nodes.table:
    table = nodes.table(classes=["results-table"])
    group = nodes.tgroup(cols=len(head))
    table += group
    group.extend(nodes.colspec(colwidth=1) for _ in head)

    def row(cells: Row) -> nodes.row:
        r = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += nodes.paragraph(text=_fmt(cell))
            r += entry
        return r

    thead = nodes.thead()
    thead += row(head)
    tbody = nodes.tbody()
    tbody.extend(row(r) for r in rows)
    group += thead
    group += tbody
    return table


class ResultsTable(SphinxDirective):
    """``results-table``: a JSON result file of ``docs/`` as a table, with its command."""

    required_arguments = 1
    option_spec = {
        "kind": lambda arg: directives.choice(arg, list(KINDS)),
        "command": directives.unchanged,
    }

    def run(self) -> list[nodes.Node]:
        """Read the JSON, build the table, say which command made it."""
        rel = self.arguments[0]
        path = Path(self.env.srcdir) / rel
        kind = self.options.get("kind")
        if kind is None:
            raise self.error(f"results-table {rel}: give :kind: (one of {sorted(KINDS)})")
        if not path.is_file():
            raise self.error(f"results-table: no file {path} (paths are relative to docs/)")
        self.env.note_dependency(str(path))
        try:
            data = json.loads(path.read_text())
            head, rows = KINDS[kind](data)
        except (json.JSONDecodeError, KeyError, TypeError) as err:
            raise self.error(
                f"results-table {rel}: not a {kind!r} result ({type(err).__name__}: {err}); "
                "was it written by the script named in :command:?") from err
        if not rows:
            raise self.error(f"results-table {rel}: no {kind!r} rows in the file")
        command = self.options.get("command") or data.get("command")
        caption = nodes.paragraph()
        caption += nodes.Text("From ")
        caption += nodes.literal(text=f"docs/{rel}")
        if command:
            caption += nodes.Text(", made by ")
            caption += nodes.literal(text=command)
        caption += nodes.Text(".")
        return [caption, _table(head, rows)]


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directive."""
    app.add_directive("results-table", ResultsTable)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
