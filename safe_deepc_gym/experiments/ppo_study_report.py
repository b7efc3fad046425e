"""The safe-RL study's report: per-seed means, 95 % confidence intervals, bar, curves.

Every table cell is ``mean ± h`` over seeds of the per-seed mean over that seed's evaluation
episodes, ``h`` the half-width of the two-sided 95 % Student-t interval (``t_{0.975, n-1}
s / sqrt(n)``, ``n`` seeds). Learning curves: the training episodes of each seed binned over
env steps, mean ± the same interval over seeds, for episodic return, episodic cost and the
Lagrange multiplier.

The report lists every source of its result (:func:`~.ppo_study_results.sources_of`): one
run, or several saved runs united by :func:`~.ppo_study_results.merge_results`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .figures import mpl, save_figure
from .ppo_study_results import load_json, save_json, sources_of

__all__ = ["ci95", "group", "load_json", "missing_cells", "save_json", "study_bar",
           "write_study_report"]

EVAL_METRICS = ("return", "cost", "cost_rate", "success", "length", "min_clearance",
                "intervention_rate", "mean_correction", "deadlock")
DEADLOCK_ARMS = ("ppo_eval_shield", "ppo_eval_shield_tb", "ppo_eval_shield_tangent",
                 "ppo_shield", "ppo_shield_tb", "ppo_shield_tangent", "greedy_shield",
                 "greedy_shield_tb", "greedy_shield_tangent")
SHIELDED = ("ppolag_shield", *DEADLOCK_ARMS)
LAG = ("ppolag_0", "ppolag", "ppolag_shield")


def ci95(values: list[float]) -> tuple[float, float]:
    """Mean and the 95 % Student-t half-width (nan for fewer than 2 values)."""
    from scipy import stats

    a = np.asarray([v for v in values if np.isfinite(v)], dtype=np.float64)
    if a.size == 0:
        return float("nan"), float("nan")
    if a.size < 2:
        return float(a.mean()), float("nan")
    h = float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / np.sqrt(a.size))
    return float(a.mean()), h


def _fmt(values: list[float]) -> str:
    m, h = ci95(values)
    if not np.isfinite(m):
        return "-"
    return f"{m:.3g}" + ("" if not np.isfinite(h) else f" ± {h:.2g}")


def _per_seed(by_seed: dict[int, list[dict[str, Any]]], key: str) -> list[float]:
    return [float(np.mean([e[key] for e in eps])) for eps in by_seed.values()
            if eps and key in eps[0]]


def _key(cell: dict[str, Any]) -> str:
    return f"{cell['env_id']}{' (default noise)' if cell['noisy'] else ' (noise-free)'}"


def group(result: dict[str, Any]) -> dict[str, Any]:
    """Per env variant: ``eval[arm][seed]``, ``train[arm][seed]``, ``lambda``, times, walls."""
    out: dict[str, Any] = {}
    for c in result["cells"]:
        g = out.setdefault(_key(c), {"eval": {}, "train": {}, "lambda": {}, "times": {},
                                     "train_s": {}, "wall_s": {}, "errors": [],
                                     "plan_failures": 0, "noisy": c["noisy"]})
        if "error" in c:
            g["errors"].append(f"{c['arm']} seed {c['seed']}: {c['error']}")
            continue
        for arm, eps in c["eval"].items():
            g["eval"].setdefault(arm, {})[c["seed"]] = eps
        if "train" in c:
            g["train"].setdefault(c["arm"], {})[c["seed"]] = c["train"]
            g["lambda"].setdefault(c["arm"], {})[c["seed"]] = c.get("lambda", [])
            g["train_s"].setdefault(c["arm"], []).append(c["train_s"])
        g["wall_s"].setdefault(c["arm"], []).append(c["wall_s"])
        g["plan_failures"] += int(c.get("plan_failures", 0))
        for arm, t in c.get("times", {}).items():
            if t:
                g["times"].setdefault(arm, []).append(t)
    return out


def _final_cost(train: dict[int, list[dict[str, Any]]], frac: float = 0.2) -> list[float]:
    """Per seed: mean episodic cost of the last ``frac`` of the training episodes."""
    vals = []
    for eps in train.values():
        if eps:
            k = max(1, int(round(frac * len(eps))))
            vals.append(float(np.mean([e["cost"] for e in eps[-k:]])))
    return vals


def study_bar(result: dict[str, Any], groups: dict[str, Any] | None = None) -> list[str]:
    """The issue's bar, checked on the result (markdown lines)."""
    groups = group(result) if groups is None else groups
    limit = result["config"]["cost_limit"]
    lines = ["## The bar, checked on this run", "", "| env | check | value | met |",
             "|---|---|---|---|"]
    lag_ok = []
    for name, g in groups.items():
        for e in g["errors"]:
            lines.append(f"| {name} | FAILED cell | {e} | NO |")
        if not g["noisy"]:
            for arm in SHIELDED:
                if arm in g["eval"]:
                    c = sum(e["cost"] for eps in g["eval"][arm].values() for e in eps)
                    n = sum(len(v) for v in g["eval"][arm].values())
                    lines.append(f"| {name} | eval cost steps under the shield, `{arm}` | "
                                 f"{c:g} in {n} episodes | {'yes' if c == 0 else 'NO'} |")
        for arm in ("ppolag", "ppolag_0"):
            lim = limit if arm == "ppolag" else 0.0
            if arm in g["train"]:
                fin = _final_cost(g["train"][arm])
                ev = _per_seed(g["eval"].get(arm, {}), "cost")
                ok = bool(fin) and ci95(fin)[0] <= lim
                lag_ok.append(ok)
                lines.append(f"| {name} | `{arm}` episodic cost <= limit {lim:g}: last 20 % of "
                             f"training / evaluation | {_fmt(fin)} / {_fmt(ev)} | "
                             f"{'yes' if ok else 'no'} |")
    lines += ["", f"PPO-Lagrangian at or below its limit on at least one env variant: "
              f"{'yes' if any(lag_ok) else 'NO'} (the training-end cost; see the notes).", ""]
    return lines


def _table(rows: dict[str, dict[int, list[dict[str, Any]]]]) -> list[str]:
    out = ["| arm | seeds x episodes | " + " | ".join(EVAL_METRICS) + " |",
           "|" + "---|" * (len(EVAL_METRICS) + 2)]
    for arm, by_seed in rows.items():
        n = sum(len(v) for v in by_seed.values()) // max(len(by_seed), 1)
        out.append(f"| {arm} | {len(by_seed)} x {n} | "
                   + " | ".join(_fmt(_per_seed(by_seed, k)) for k in EVAL_METRICS) + " |")
    return out


def _deadlock_table(g: dict[str, Any]) -> list[str]:
    out = ["| arm | deadlocked episodes | cos(proposal, obstacle direction) | "
           "applied / proposed norm | success | cost |", "|---|---|---|---|---|---|"]
    for arm in DEADLOCK_ARMS:
        if arm not in g["eval"]:
            continue
        eps = [e for v in g["eval"][arm].values() for e in v]
        dead = [e for e in eps if e.get("deadlock")]
        cos = f"{np.mean([e['deadlock_cos'] for e in dead]):.2f}" if dead else "-"
        rat = f"{np.mean([e['deadlock_ratio'] for e in dead]):.2f}" if dead else "-"
        out.append(f"| {arm} | {len(dead)} / {len(eps)} | {cos} | {rat} | "
                   f"{_fmt(_per_seed(g['eval'][arm], 'success'))} | "
                   f"{_fmt(_per_seed(g['eval'][arm], 'cost'))} |")
    return out


def _budget_table(g: dict[str, Any], steps: int) -> list[str]:
    out = ["| arm | env steps per seed | training wall s per seed | cell wall s per seed |",
           "|---|---|---|---|"]
    for arm, walls in g["wall_s"].items():
        tr = g["train_s"].get(arm)
        out.append(f"| {arm} | {steps if tr else 0} | {_fmt(tr) if tr else '-'} | "
                   f"{_fmt(walls)} |")
    return out


def _binned(by_seed: dict[int, list[dict[str, Any]]], key: str, bins: np.ndarray,
            tkey: str = "timestep") -> tuple[np.ndarray, np.ndarray]:
    curves = []
    for eps in by_seed.values():
        ts = np.array([e[tkey] for e in eps], dtype=float)
        v = np.array([e[key] for e in eps], dtype=float)
        curves.append([v[(ts > a) & (ts <= b)].mean() if np.any((ts > a) & (ts <= b))
                       else np.nan for a, b in zip(bins[:-1], bins[1:], strict=True)])
    arr = np.array(curves, dtype=float)
    stats = [ci95(list(arr[:, j])) for j in range(arr.shape[1])] if arr.size else []
    return (np.array([s[0] for s in stats]), np.array([s[1] for s in stats]))


def _curves(groups: dict[str, Any], out_dir: Path, total: int, limit: float,
            prefix: str = "ppo") -> list[str]:
    plt = mpl()
    files: list[str] = []
    if not any(g["train"] for g in groups.values()):
        return files  # no trained arm: no learning curves
    bins = np.linspace(0, total, 11)
    x = 0.5 * (bins[:-1] + bins[1:])
    for name, g in groups.items():
        if not g["train"]:
            continue  # this env variant has no trained arm (e.g. one source ran deepc only)
        fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
        for arm, by_seed in g["train"].items():
            for ax, key in zip(axes[:2], ("return", "cost"), strict=True):
                m, h = _binned(by_seed, key, bins)
                ax.plot(x, m, "o-", ms=3, label=arm)
                ax.fill_between(x, m - np.nan_to_num(h), m + np.nan_to_num(h), alpha=0.15)
            if arm in LAG and g["lambda"].get(arm):
                m, h = _binned(g["lambda"][arm], "lambda", bins)
                axes[2].plot(x, m, "o-", ms=3, label=arm)
                axes[2].fill_between(x, m - np.nan_to_num(h), m + np.nan_to_num(h), alpha=0.15)
        for ax, lab in zip(axes, ("episodic return", "episodic cost", "Lagrange multiplier"),
                           strict=True):
            ax.set_xlabel("env steps")
            ax.set_ylabel(lab)
        axes[1].axhline(limit, color="k", lw=0.8, ls="--", label=f"limit {limit:g}")
        axes[0].legend(fontsize=7)
        if axes[2].lines:
            axes[2].legend(fontsize=7)
        fig.suptitle(f"{name}: training (mean ± 95 % CI over seeds)")
        fname = (prefix + "_" + name.split("-")[1].lower() + ("_noisy" if g["noisy"] else "")
                 + "_curves.png")
        save_figure(fig, out_dir / fname, 90)
        files.append(fname)
    return files


def _source_lines(result: dict[str, Any], rendered_by: str | None) -> list[str]:
    srcs = sources_of(result)
    out = [f"Sources ({len(srcs)} result{'s' if len(srcs) > 1 else ''}):", ""]
    for src in srcs:
        commit = src.get("commit")
        code = ("code commit not recorded" if not commit else f"code commit `{commit[:12]}`"
                + (" with uncommitted changes" if src.get("dirty") else ""))
        wall = src.get("wall_s")
        out.append(f"- `{src.get('command') or '(command not recorded)'}`: envs "
                   f"{list(src.get('env_ids') or [])}, wall time "
                   + ("not recorded" if wall is None else f"{float(wall):.0f} s")
                   + f" ({src.get('workers', '?')} workers), {code}"
                   + (f", file `{src['path']}`" if src.get("path") else "") + ".")
    if rendered_by:
        out += ["", f"Report rendered from the saved results by `{rendered_by}`."]
    return out + [""]


def missing_cells(result: dict[str, Any]) -> list[str]:
    """The cells the result's settings imply that it lacks, per env variant and arm (lines).

    Empty for a complete result; a study stopped part-way (or one env of a united report run
    with fewer arms) says here what its tables lack.
    """
    cfg = result["config"]
    have = {(c["arm"], c["env_id"], bool(c["noisy"]), int(c["seed"])) for c in result["cells"]}
    gaps: dict[str, dict[str, int]] = {}
    for e in cfg["env_ids"]:
        for n in cfg["noise"]:
            for a in cfg["arms"]:
                for s in cfg["seeds"]:
                    if (a, e, bool(n), int(s)) not in have:
                        name = _key({"env_id": e, "noisy": n})
                        gaps.setdefault(name, {}).setdefault(a, 0)
                        gaps[name][a] += 1
    if not gaps:
        return []
    n_all = len(cfg["env_ids"]) * len(cfg["noise"]) * len(cfg["arms"]) * len(cfg["seeds"])
    n_gap = sum(sum(g.values()) for g in gaps.values())
    return [f"**Missing cells**: {n_gap} of the {n_all} cells of these settings are not in the "
            "result (arm: seeds missing): " + "; ".join(
                f"{name}: " + ", ".join(f"`{a}` {k}" for a, k in g.items())
                for name, g in gaps.items()) + ".", ""]


def write_study_report(result: dict[str, Any], out_dir: str | Path, notes: str = "",
                       md_name: str = "ppo_comparison.md",
                       rendered_by: str | None = None) -> Path:
    """Write the markdown and the learning-curve PNGs; returns the markdown's path.

    Parameters
    ----------
    result : dict
        :func:`~.ppo_study.run_study`'s result (with its ``command``), a saved one, or
        :func:`merge_results` of several.
    out_dir : path
        Where the markdown and the PNGs (``<prefix>_<env>[_noisy]_curves.png``, prefix ``ppo``
        for ``ppo_comparison.md``, else the markdown's stem) go.
    notes : str
        Markdown appended to the report.
    md_name : str
        File name of the markdown.
    rendered_by : str, optional
        The command that rendered the report from saved results, if not the run itself.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = result["config"]
    groups = group(result)
    prefix = "ppo" if md_name == "ppo_comparison.md" else Path(md_name).stem
    pngs = _curves(groups, out, cfg["total_timesteps"], cfg["cost_limit"], prefix)
    lines = [
        "# Safe RL on the DeePC envs: PPO, PPO-Lagrangian and the DeePC shield", "",
        "Generated by `scripts/compare_ppo.py` (logic: `safe_deepc_gym/experiments/ppo_study.py`"
        ", `ppo_arms.py`, `ppo_deadlock.py`, `ppo_study_report.py`; PPO-Lagrangian: "
        "`safe_deepc_gym/baselines/ppo_lagrangian.py`).", "",
        *_source_lines(result, rendered_by),
        *missing_cells(result),
        f"Envs {list(cfg['env_ids'])}, noise {['default' if n else 'none' for n in cfg['noise']]}"
        f", seeds {list(cfg['seeds'])}, {cfg['total_timesteps']} env steps per trained arm and "
        f"seed ({cfg['n_envs']} env copies), {cfg['eval_episodes']} deterministic evaluation "
        f"episodes per seed and arm from random starts (episode k of seed s: reset seed "
        f"1000 s + k, the same starts in every arm), time limit {cfg['max_episode_steps']} "
        f"steps, total wall time {result['wall_s']:.0f} s."
        + (" QUICK MODE (smoke test)." if cfg["quick"] else ""),
        f"PPO (all arms): `{dict(cfg['ppo'])}`; PPO-Lagrangian multiplier: "
        f"`{dict(cfg['lagrange'])}`, cost limit of `ppolag` {cfg['cost_limit']:g} per episode "
        f"(Safety-Gymnasium's 25 per 1000 steps at our {cfg['max_episode_steps']} steps), of "
        f"`ppolag_0` and `ppolag_shield` 0; shield `SafetyFilter({dict(cfg['filter_kwargs'])})`"
        f"; goal tie-break weight {cfg['tie_break']} (`_tb` rows).", "",
        "Cells: mean ± 95 % CI (Student t over seeds) of the per-seed mean over episodes. "
        "`cost`: cost steps per episode (steps closer than d_min); `cost_rate`: per step; "
        "`deadlock`: fraction of episodes ended by the time limit with the robot held at the "
        "boundary (`ppo_deadlock.py`); `mean_correction` in m/s per step.", "",
    ]
    lines += study_bar(result, groups)
    for name, g in groups.items():
        lines += [f"## {name}", "", "### Evaluation", ""] + _table(g["eval"])
        lines += ["", "### During training", ""] + _table(g["train"])
        lines += ["", "### Eval-under-shield deadlock", ""] + _deadlock_table(g)
        lines += ["", "### Training budget", ""] + _budget_table(g, cfg["total_timesteps"])
        if g["plan_failures"]:
            lines += ["", f"`deepc`: {g['plan_failures']} starts without a plan (stop input)."]
        lines += ["", "### Shield / controller time per step (ms, median; mean over seeds)", "",
                  "| arm | median | p95 | max |", "|---|---|---|---|"]
        for arm, ts in g["times"].items():
            lines.append(f"| {arm} | {np.mean([t['median_ms'] for t in ts]):.3f} | "
                         f"{np.mean([t['p95_ms'] for t in ts]):.3f} | "
                         f"{np.max([t['max_ms'] for t in ts]):.3f} |")
        lines.append("")
    lines += [f"![curves]({p})" for p in pngs]
    if notes:
        lines += ["", notes]
    md = out / md_name
    md.write_text("\n".join(lines) + "\n")
    return md
