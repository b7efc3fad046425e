"""The reproduction's document ``docs/reproduction.md``, rendered from a Markdown template.

:func:`render_document` writes the page for the runs of
:func:`~safe_deepc_gym.experiments.reproduction.reproduce.reproduce_all`: Table 1 beside the
paper's values (:func:`table1_markdown`), the acceptance bar of Algorithm 4's row
(:func:`bar_check`), the variants, the scene runs, the figures and where and why our numbers
differ from the paper's.

The document's text lives in ``report_template.md`` beside this module: named blocks of
Markdown with :meth:`str.format` fields (a field carries its number format, e.g.
``{min_clearance:.4f}``). This module only measures, chooses the blocks that apply to a run
(which methods ran, which quadcopter mode flew, which variants exist) and fills their fields.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .scenes import NOT_COUNTED, PAPER_SCENES, SceneRun, scenes_markdown
from .table1 import METHODS, PAPER_CLEARANCE, PAPER_TABLE1, MethodRun, Table1Result

__all__ = [
    "SOLVER_NAMES",
    "bar_check",
    "render_document",
    "table1_markdown",
    "templates",
]

#: How the documents name the tracker's ``solver`` options: ``(name, what it is)``.
SOLVER_NAMES: dict[str, tuple[str, str]] = {
    "daqp": ("DAQP", "a dual active-set solver in C, persistent model, KKT-checked, ProxQP "
                     "fallback"),
    "active_set": ("our numpy Goldfarb-Idnani solver", "dual active set, KKT-checked, ProxQP "
                                                       "fallback"),
    "proxsuite": ("ProxQP", "dense backend, persistent, warm-started"),
}
_BLOCK = re.compile(r"^<!-- template: ([a-z0-9_]+) -->$", re.MULTILINE)
_NAN = float("nan")


@cache
def templates() -> dict[str, str]:
    """The named blocks of ``report_template.md`` (surrounding newlines dropped)."""
    text = resources.files(__package__).joinpath("report_template.md").read_text("utf-8")
    parts = _BLOCK.split(text)
    return {name: body.strip("\n") for name, body in zip(parts[1::2], parts[2::2], strict=True)}


def _fill(block: str, /, **fields: Any) -> str:
    """The template ``block`` with its fields filled."""
    return templates()[block].format(**fields)


def _join(block: str, rows: Any, sep: str = ", ") -> str:
    """``sep``-joined template ``block`` filled with every dict of ``rows``."""
    return sep.join(_fill(block, **row) for row in rows)


# ------------------------------------------------------------------------------- tables
def table1_markdown(result: Table1Result) -> str:
    """Markdown table: our values beside the paper's (``ours / paper``) for every method."""
    names = [m for m in METHODS if m in result.runs]
    d = float(result.scene.d_min)
    quantities: list[tuple[str, Callable[[MethodRun], str], Callable[[str], str]]] = [
        ("Offline computation time (s)", lambda r: f"{r.offline_total:.3f}",
         lambda m: f"{PAPER_TABLE1[m][0]:.3f}"),
        ("Online computation time (s)", lambda r: f"{r.online_s:.3f}",
         lambda m: f"{PAPER_TABLE1[m][1]:.3f}"),
        ("Running step t_end (step)", lambda r: f"{r.steps}" + ("" if r.reached else
                                                                  " (not reached)"),
         lambda m: f"{PAPER_TABLE1[m][2]}"),
        ("Online computation time per step (s)", lambda r: f"{r.per_step:.5f}",
         lambda m: f"{PAPER_TABLE1[m][3]:.4f}"),
        ("Control cost J_p (literal formula)", lambda r: f"{r.cost:.2f}",
         lambda m: f"{PAPER_TABLE1[m][4]:.2f}"),
        ("Control cost dt * J_p (our reading of the paper's scaling)",
         lambda r: f"{r.cost_dt:.2f}", lambda m: f"{PAPER_TABLE1[m][4]:.2f}"),
        (f"Minimum clearance (m), d_min = {d}",
         lambda r: f"{r.min_clearance:.4f}" + (" ✓" if r.min_clearance >= d - 1e-9 else " ✗"),
         lambda m: PAPER_CLEARANCE[m]),
    ]
    rows = [_fill("table1_row", label=label, cells=_join("table1_cell", (
        {"ours": ours(result.runs[m]), "paper": paper(m)} for m in names), " | "))
        for label, ours, paper in quantities]
    head = _fill("table1_head", methods=" | ".join(names),
                 separators=" | ".join("---" for _ in names))
    return "\n".join([head, *rows]) + "\n"


def bar_check(result: Table1Result) -> list[tuple[str, bool, str]]:
    """The acceptance bar for Algorithm 4's row: ``(criterion, met, measured)``."""
    r = result.runs.get("Algorithm 4")
    if r is None:
        return []
    d = float(result.scene.d_min)
    return [
        ("reaches the target", r.reached, f"t_end = {r.steps}"),
        (f"clearance >= d_min = {d} m at every step", r.min_clearance >= d - 1e-9,
         f"min {r.min_clearance:.4f} m"),
        ("online time per step < 0.0022 s", r.per_step < 0.0022, f"{r.per_step:.6f} s"),
        ("offline time <= 6.382 / 50 = 0.1276 s", r.offline_total <= 6.382 / 50,
         f"{r.offline_total:.4f} s"),
    ]


# ------------------------------------------------------------------------------ the doc
def _rel(p: Path, doc: Path) -> str:
    try:
        return str(Path(p).resolve().relative_to(doc.resolve().parent))
    except ValueError:
        return str(p)


def render_document(table: Table1Result, sruns: list[SceneRun], figs: dict[str, Path],
                    record: dict[str, Any], doc: Path, command: str) -> str:
    """The Markdown of ``docs/reproduction.md`` for these runs.

    Parameters
    ----------
    table : Table1Result
    sruns : list of SceneRun
    figs : dict
        Figure key (``"fig11"``, ...) -> file written.
    record : dict
        The JSON record of ``reproduce_all`` (seed, machine, variants, wall time).
    doc : Path
        Where the document goes (figure links are relative to it).
    command : str
        The command quoted in the document.
    """
    r = table.runs
    st = table.settings
    d_min = float(table.scene.d_min)
    m = record["machine"]
    w = st["alg4_weights"]
    breakdown = "; ".join(
        _fill("offline_item", method=name, times=_join("offline_time", (
            {"name": k, "seconds": v} for k, v in run.offline_s.items())))
        for name, run in r.items())
    lines = [_fill(
        "head", wall_time_s=record["wall_time_s"], command=command, seed=record["seed"],
        results_json=_rel(Path(doc.parent / "figures" / "repro_results.json"), doc),
        cpu=m["cpu"], python=m["python"], numpy=m["numpy"], scipy=m["scipy"],
        highspy=m["highspy"], proxsuite=m["proxsuite"], daqp=m.get("daqp", "?"), d_min=d_min,
        T=st["T"], T_ini=st["T_ini"], N=st["N"], n_sets_before=st["n_sets_before"],
        n_sets=st["n_sets"], table1=table1_markdown(table), offline_breakdown=breakdown,
        data_collection_s=table.data_collection_s), ""]
    bar = bar_check(table)
    if bar:
        lines += [_fill("bar_head"), _join("bar_row", (
            {"criterion": c, "met": "yes" if ok else "NO", "measured": mm}
            for c, ok, mm in bar), "\n"), ""]
    variants = record.get("table1_variants", [])
    if variants:
        lines += [_fill("variants_head"), _join("variants_row", (
            v | {"not_reached": "" if v["reached"] else " (not reached)"} for v in variants),
            "\n"), ""]
    sub = r.get("Subspace identification DeePC")
    tr_opts = ", ".join(f"{k}={v!r}" for k, v in st.get("alg4_tracker_options", {}).items())
    objective = (_fill("objective_weighted", q=w[0], r=w[1]) if w is not None
                 else _fill("objective_pure"))
    lines.append(_fill(
        "methods", tracker_options=tr_opts or "none", objective=objective,
        n4sid_order=sub.extras.get("n4sid_order", "?") if sub is not None else "?",
        fig11=_rel(figs["fig11"], doc), fig12=_rel(figs["fig12"], doc), d_min=d_min,
        scenes_table=scenes_markdown(sruns)))
    lines += [_fill("scene_failure", name=name, error=err)
              for name, err in record.get("scene_failures", {}).items()]
    lines += [_scene_item(s) for s in sruns]
    lines.append("")
    quad = next((q for q in sruns if q.scene_name == "quadcopter_walls"), None)
    six = next((q for q in sruns if q.scene_name == "six_obstacles"), None)
    captions = {
        "fig9": _fill("caption_fig9"),
        "fig10": _fill("caption_fig10",
                       pipeline="" if quad is None or quad.pipeline is None
                       else f"; {quad.pipeline}",
                       set_shape="box" if quad is None else quad.set_shape),
        "fig6": _fill("caption_fig6", tracked="" if six is None or six.set_shape == "homothety"
                      else f", and the {six.set_shape} sets the tracked run follows (c)"),
        "fig7": _fill("caption_fig7", set_shape="homothetic" if six is None
                      or six.set_shape == "homothety" else six.set_shape),
    }
    for key, cap in captions.items():
        if key in figs:
            lines += [_fill("figure", caption=cap, path=_rel(figs[key], doc)), ""]
    lines += _differences(table, sruns, record)
    return "\n".join(lines) + "\n"


def _scene_item(s: SceneRun) -> str:
    """The settings and timing item of one scene run."""
    cfg = s.settings
    h = s.homothety
    return _fill(
        "scene_item", scene=s.scene_name, env_id=s.env_id, T=cfg.get("T"),
        T_ini=cfg.get("T_ini"), N=cfg.get("N"),
        problem="ROPT (12)" if cfg.get("robust") else "OPT (11)", set_shape=s.set_shape,
        pipeline="" if s.pipeline is None else _fill("scene_pipeline", pipeline=s.pipeline,
                                                     quad_mode=s.quad_mode),
        tracker=cfg.get("tracker"),
        offline=_join("scene_offline", ({"name": k, "seconds": v}
                                        for k, v in s.offline_s.items())),
        not_counted=NOT_COUNTED,
        mean_ms=1e3 * s.per_step, median_ms=1e3 * float(np.median(s.qp_s)),
        p95_ms=1e3 * float(np.percentile(s.qp_s, 95)), max_ms=1e3 * float(np.max(s.qp_s)),
        loop_ms=1e3 * s.loop_per_step, fallbacks=s.fallbacks,
        homothetic="" if h is None or h.plan is s.plan else _fill(
            "scene_homothetic", before=h.sets_before, after=h.sets_after,
            seconds=h.planning_s))


def _verdict(clearance: float, d_min: float) -> str:
    return "violated" if clearance < d_min - 1e-9 else "respected"


def _differences(table: Table1Result, sruns: list[SceneRun], record: dict[str, Any]) -> list[str]:
    r = table.runs
    st = table.settings
    d_min = float(table.scene.d_min)
    out = [_fill("differences_head"), "", _fill("diff_layouts")]
    lb = float(st.get("jp_lower_bound", _NAN))
    d0 = float(np.linalg.norm(np.asarray(table.scene.target.center)
                              - np.asarray(table.scene.start)))
    mean_s = [run.cost / max(run.steps, 1) for run in r.values()] or [_NAN]
    if r:
        out.append(_fill(
            "diff_cost", lower_bound=lb, lower_bound_dt=0.1 * lb, first_term=30 * d0 ** 2,
            mean_lo=min(mean_s), mean_hi=max(mean_s), mean_constant_speed=10 * d0 ** 2,
            costs=_join("diff_cost_item", ({"method": n, "cost": run.cost,
                                            "cost_dt": run.cost_dt} for n, run in r.items())),
            ratios=_join("diff_cost_ratio", ({"method": n,
                                              "ratio": run.cost_dt / PAPER_TABLE1[n][4]}
                                             for n, run in r.items() if n in PAPER_TABLE1))))
    solver = str(st.get("alg4_tracker_options", {}).get("solver", "proxsuite"))
    name, kind = SOLVER_NAMES.get(solver, (f"`{solver}`", "tracker option"))
    out.append(_fill("diff_hardware", solver=name, solver_kind=kind))
    alg4 = r.get("Algorithm 4")
    if alg4 is not None:
        ex = alg4.extras
        out.append(_fill(
            "diff_alg4_steps", steps=alg4.steps, n_sets=st["n_sets"],
            n_sets_before=st["n_sets_before"], n_references=ex.get("n_references", "?"),
            spacing=ex.get("mean_reference_spacing_m", _NAN),
            path_length=ex.get("planned_path_length_m", _NAN),
            steps_with_switch=ex.get("steps_with_switch", "?"),
            max_advance=ex.get("max_sets_advanced_per_step", "?")))
        out.append(_weights_item(st["alg4_weights"], record.get("table1_variants", [])))
    mip = r.get("MIP-based DeePC")
    if mip is not None:
        out.append(_fill(
            "diff_mip", min_clearance=mip.min_clearance, d_min=d_min,
            verdict=_verdict(mip.min_clearance, d_min),
            waypoint_clearance=mip.extras.get("waypoint_min_clearance", _NAN),
            mip_s=mip.offline_s.get("mip", _NAN), binaries=mip.extras.get("mip_binaries", "?")))
    mpc = r.get("MPC")
    if mpc is not None:
        out.append(_fill("diff_mpc", min_clearance=mpc.min_clearance,
                         verdict=_verdict(mpc.min_clearance, d_min)))
    sub = r.get("Subspace identification DeePC")
    if sub is not None and alg4 is not None:
        out.append(_fill(
            "diff_subspace", order=sub.extras.get("n4sid_order", "?"), sub_steps=sub.steps,
            alg4_steps=alg4.steps, sub_cost=sub.cost, alg4_cost=alg4.cost,
            n4sid_s=sub.offline_s.get("n4sid", _NAN)))
    for s in sruns:
        if s.scene_name == "quadcopter_walls":
            out.append(_quadcopter_difference(s, PAPER_SCENES.get(s.scene_name, {})))
        if s.scene_name == "six_obstacles":
            h = s.homothety
            out.append(_fill("diff_six", sets_before=s.sets_before, sets_after=s.sets_after,
                             hom_before=h.sets_before if h else "?",
                             hom_after=h.sets_after if h else "?", set_shape=s.set_shape,
                             steps=s.steps, min_clearance=s.min_clearance, d_min=s.d_min))
    out.append("")
    return out


def _weights_item(w: Any, variants: list[dict[str, Any]]) -> str:
    """The "Weights" item: Table 1's weights, then what the measured variants showed."""
    vdemo = next((v for v in variants if v["method"] == "Algorithm 4"
                  and v["set_shape"] == "homothety"), None)
    vpure = next((v for v in variants if v["weights"] is None), None)
    vbox = next((v for v in variants if v["set_shape"] == "box"), None)
    msg = _fill("diff_weights", q=w[0], r=w[1]) + " "
    if vdemo is not None:
        msg += _fill("diff_weights_demo", **vdemo) + " "
    if vpure is not None:
        msg += (_fill("diff_weights_pure_reached", **vpure) if vpure["reached"] else _fill(
            "diff_weights_pure_stalled", **vpure, position=", ".join(
                f"{x:.2f}" for x in vpure.get("final_position", []))))
    if vbox is not None:
        msg += " " + _fill("diff_weights_box", **vbox)
    return msg


def _num(v: Any) -> str:
    """A scalar weight as ``%g`` (anything else as given)."""
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def _damping_text(q_other: Any) -> str:
    """``Q_other`` of the quadcopter as words: velocity / attitude / rate weights."""
    q = np.asarray(q_other, dtype=np.float64).ravel() if q_other is not None else np.zeros(0)
    if q.size == 9 and all(np.all(q[k:k + 3] == q[k]) for k in (0, 3, 6)):
        return _fill("quad_damping", velocity=q[0], attitude=q[3], rate=q[6])
    return _fill("quad_damping_other", q_other=q_other)


def _quadcopter_difference(s: SceneRun, p: dict[str, Any]) -> str:
    """The "Quadcopter" item of the differences: the run's pipeline and what it flew."""
    ex = s.extras
    h = s.homothety
    cfg = s.settings
    tr = cfg.get("tracker", {}) if isinstance(cfg.get("tracker"), dict) else {}
    head = _fill("quad_head", pipeline=s.pipeline, quad_mode=s.quad_mode,
                 outcome="reached" if s.reached else "did NOT reach", steps=s.steps,
                 paper_steps=p.get("steps"), min_clearance=s.min_clearance, d_min=s.d_min,
                 fallbacks=s.fallbacks)
    lo, hi = ex.get("U_thrust_lo_n", _NAN), ex.get("U_thrust_hi_n", _NAN)
    tmin, tmax = ex.get("thrust_min_n", _NAN), ex.get("thrust_max_n", _NAN)
    flown = _fill("quad_flown", tmin=tmin, tmax=tmax, range_pct=100 * (tmax - tmin) / (hi - lo),
                  lo=lo, hi=hi, in_U=ex.get("thrusts_in_U"),
                  max_speed=ex.get("max_speed_m_s", _NAN),
                  mean_speed=ex.get("mean_speed_m_s", _NAN),
                  max_attitude=ex.get("max_abs_attitude_rad", _NAN))
    steps_paper = float(p.get("steps") or 100)
    paper_v = ex.get("paper_steps_speed_m_s", _NAN)
    mean_vx = ex.get("mean_x_speed_m_s", _NAN)
    common = {"predictor": str(tr.get("predictor", "deepc")).replace("_", "-"),
              "solver": tr.get("solver"), "set_shape": s.set_shape, "flown": flown,
              "x_distance": ex.get("x_distance_m", "?"), "mean_vx": mean_vx,
              "paper_steps": steps_paper, "paper_v": paper_v, "T": cfg.get("T")}
    if s.quad_mode == "thrust":
        dither = float(cfg.get("dither", 1.0))
        body = _fill(
            "quad_thrust", **common, lo=lo, hi=hi, T_ini=cfg.get("T_ini"), N=cfg.get("N"),
            hold_gain=cfg.get("hold_gain", 1.0), dither=dither,
            dither_n=dither * (hi - lo) / 2, Q=_num(tr.get("Q")), R=_num(tr.get("R")),
            hover=ex.get("hover_thrust_n", _NAN), damping=_damping_text(tr.get("Q_other")),
            lookahead=tr.get("lookahead"), max_vx=ex.get("max_x_speed_m_s", "?"),
            steps=s.steps, times_ours=paper_v / mean_vx,
            times_peak=paper_v / ex.get("max_speed_m_s", _NAN))
    else:
        body = _fill("quad_velocity", **common,
                     v_bound=ex.get("velocity_command_bound_m_s", "?"),
                     min_steps=ex.get("min_steps_at_bound", "?"))
    tail = _fill(
        "quad_tail", steps_ratio=s.steps / steps_paper,
        hom_before=h.sets_before if h else "?", hom_after=h.sets_after if h else "?",
        hom_kept=f"{h.sets_after / h.sets_before:.2f}" if h else "?", set_shape=s.set_shape,
        sets_before=s.sets_before, sets_after=s.sets_after, offline=s.offline_total,
        plan_s=s.offline_s.get("plan", _NAN), build_s=s.offline_s.get("deepc_build", _NAN))
    return head + " " + body + " " + tail
