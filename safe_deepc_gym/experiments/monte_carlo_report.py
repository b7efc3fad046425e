"""The Monte Carlo's cell summaries, its Markdown table and the bar check of its targets.

A cell is one ``(arm, env, noise)``. Per cell: runs, reach (policy) / success (shield) rate,
true-state violations (steps with ``info["clearance"] < d_min`` and runs with any), cost steps,
the minimum true clearance minus ``d_min``, interventions (shield), fallback steps (the
tracker's ``fallback_shifted + fallback_stop``; the shield's per-step ``fallback``), exceptions
(with their messages) and the controller's time per step (median / p95 of the wall time of
``predict()`` or ``SafetyFilter.step()``; not part of any per-step ``info``).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from .monte_carlo_moving import moving_bar, moving_summary

__all__ = ["bar_check", "summarize", "write_markdown"]


def summarize(runs: list[dict[str, Any]], step_ms: dict[str, list[float]]
              ) -> list[dict[str, Any]]:
    """One summary per ``(arm, env, noise)`` cell, in a fixed order."""
    cells: dict[str, list[dict[str, Any]]] = {}
    for r in runs:
        cells.setdefault(f"{r['arm']}/{r['env']}/{r['noise']:g}", []).append(r)
    out = []
    for key in sorted(cells):
        rs = cells[key]
        ok = [r for r in rs if r.get("exception") is None]
        steps = sum(r["steps"] for r in ok)
        mins = [r["min_clearance_minus_d_min"] for r in ok
                if r.get("min_clearance_minus_d_min") is not None]
        ms = np.asarray(step_ms.get(key, []), dtype=np.float64)
        arm, env, noise = key.split("/")
        exc = Counter(str(r["exception"]) for r in rs if r.get("exception") is not None)
        out.append({
            "cell": key, "arm": arm, "env": env, "noise": float(noise), "runs": len(rs),
            "successes": sum(bool(r["success"]) for r in ok),
            "success_rate": round(sum(bool(r["success"]) for r in ok) / max(len(rs), 1), 4),
            "steps": steps,
            "violation_steps": sum(r["violation_steps"] for r in ok),
            "violation_runs": sum(r["violation_steps"] > 0 for r in ok),
            "cost_steps": sum(r["cost_steps"] for r in ok),
            "min_clearance_minus_d_min": round(min(mins), 6) if mins else None,
            "interventions": sum(r["interventions"] for r in ok),
            "fallback_steps": sum(r["fallback_steps"] for r in ok),
            "fallback_rate": round(sum(r["fallback_steps"] for r in ok) / max(steps, 1), 5),
            "exceptions": sum(exc.values()),
            "exception_messages": dict(sorted(exc.items())),
            "timing": {"ms_median": round(float(np.median(ms)), 4) if ms.size else None,
                       "ms_p95": round(float(np.percentile(ms, 95)), 4) if ms.size else None},
            **({} if moving_summary(ok) is None else {"cost_causes": moving_summary(ok)}),
        })
    return out


def bar_check(result: dict[str, Any]) -> list[tuple[str, bool, str]]:
    """The safe-by-default bar, line by line: ``(line, met, measured)``."""
    cells = result["cells"]
    if all(c["env"].endswith("-moving") for c in cells):  # only the moving-obstacle cells
        return moving_bar(result["runs"])
    pol = [c for c in cells if c["arm"] == "policy"]
    sh = [c for c in cells if c["arm"] == "shield" and not c["env"].endswith("-moving")]
    lines: list[tuple[str, bool, str]] = []
    n = result["n_runs"]
    lines.append((">= 1,000 runs in all", n >= 1000, f"{n} runs"))
    for c in pol:
        lines.append((f"policy {c['env']} noise {c['noise']:g}: >= 95 % reach, 0 violations, "
                      "0 exceptions",
                      c["success_rate"] >= 0.95 and c["violation_steps"] == 0
                      and c["exceptions"] == 0,
                      f"reach {c['successes']}/{c['runs']}, violation steps "
                      f"{c['violation_steps']}, exceptions {c['exceptions']}"))
    for label, sel, need in (("noise-free", lambda c: c["noise"] == 0.0, 1000),
                             ("5 mm", lambda c: abs(c["noise"] - 0.005) < 1e-12, 500)):
        cs = [c for c in sh if sel(c)]
        runs = sum(c["runs"] for c in cs)
        viol = sum(c["violation_steps"] for c in cs)
        exc = sum(c["exceptions"] for c in cs)
        lines.append((f"shield {label}: 0 violations and 0 exceptions in >= {need} episodes",
                      runs >= need and viol == 0 and exc == 0,
                      f"{runs} episodes, violation steps {viol}, exceptions {exc}"))
    cs = [c for c in sh if abs(c["noise"] - 0.005) < 1e-12]
    steps = sum(c["steps"] for c in cs)
    fb = sum(c["fallback_steps"] for c in cs)
    lines.append(("shield 5 mm: fallback steps <= 2 %", bool(cs) and fb <= 0.02 * steps,
                  f"{fb}/{steps} steps ({100 * fb / max(steps, 1):.2f} %)"))
    return lines + moving_bar(result["runs"])


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def write_markdown(result: dict[str, Any], command: str) -> str:
    """The Markdown table of the cells, the command that made it and the bar check."""
    hdr = ("| arm | env | noise (m) | runs | reach / success | violation steps (runs) | "
           "min clearance - d_min (m) | cost steps | interventions | fallback steps (%) | "
           "exceptions | ms/step median | ms/step p95 |")
    rows = [hdr, "|" + "---|" * 13]
    for c in result["cells"]:
        rows.append(
            f"| {c['arm']} | {c['env']} | {c['noise']:g} | {c['runs']} | "
            f"{c['successes']}/{c['runs']} ({100 * c['success_rate']:.1f} %) | "
            f"{c['violation_steps']} ({c['violation_runs']}) | "
            f"{_fmt(c['min_clearance_minus_d_min'])} | {c['cost_steps']} | "
            f"{c['interventions']} | {c['fallback_steps']} ({100 * c['fallback_rate']:.2f}) | "
            f"{c['exceptions']} | {_fmt(c['timing']['ms_median'])} | "
            f"{_fmt(c['timing']['ms_p95'])} |")
    exc = [(c["cell"], m, n) for c in result["cells"]
           for m, n in c["exception_messages"].items()]
    parts = [
        "# Monte Carlo: DeePC policy and safety filter",
        "",
        "Made by:",
        "",
        f"    {command}",
        "",
        f"{result['n_runs']} runs in {result['timing']['wall_s']} s on "
        f"{result['timing']['workers']} worker(s). Safety is judged on the env's true position "
        "(`info[\"clearance\"]` < `d_min` is a violation step); reach / success is "
        "`info[\"is_success\"]`. Policy runs start at the scene's start; shield episodes run the "
        "random, goal-seeking and adversarial agents from the start and from random starts.",
        "",
        *rows,
        "",
    ]
    if exc:
        parts += ["## Exceptions", "", "| cell | message | count |", "|---|---|---|"]
        parts += [f"| {k} | {m.replace('|', '/')[:200]} | {n} |" for k, m, n in exc]
        parts.append("")
    mv = [c for c in result["cells"] if "cost_causes" in c]
    if mv:
        parts += ["## Cost steps by cause (moving obstacles)", "",
                  "| cell | cost steps | robot moved too close | obstacle drove at the robot "
                  "| of those, shield evading | collision steps |", "|---|---|---|---|---|---|"]
        parts += [f"| {c['cell']} | {c['cost_steps']} | {c['cost_causes']['robot']} | "
                  f"{c['cost_causes']['obstacle']} | {c['cost_causes']['obstacle_recovery']} | "
                  f"{c['cost_causes']['collision_steps']} |" for c in mv]
        parts.append("")
    parts += ["## Bar (safe by default: policy and shield targets)", ""]
    parts += [f"- {'met' if ok else 'NOT met'}: {line} ({measured})"
              for line, ok, measured in bar_check(result)]
    return "\n".join(parts) + "\n"
