"""The PPO comparison's report: per-seed statistics, the acceptance bar, tables and curves.

Every table cell is the mean ± std over seeds of the per-seed mean over episodes
(:func:`summarize` groups the episode records of :func:`~.ppo.run_comparison` by env, phase and
arm). :func:`bar_lines` checks the acceptance bar on a result: no cost under the filter on the
noise-free envs, filtered PPO at least as successful as PPO, less training cost with the filter,
and a median filter time per step of at most 0.5 ms. :func:`write_report` writes the Markdown
and the learning curves (episode return and cost over env steps, mean ± std over seeds).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .figures import mpl, save_figure

__all__ = ["bar_lines", "save_json", "summarize", "write_report"]

_METRICS = ("return", "success", "length", "any_cost", "cost", "min_clearance")
_FMETRICS = ("intervention_rate", "mean_correction", "fallbacks")


def _ms(vals: list[float]) -> str:
    a = np.asarray([v for v in vals if np.isfinite(v)], dtype=np.float64)
    if a.size == 0:
        return "-"
    return f"{a.mean():.3g} ± {a.std():.2g}"


def _per_seed(eps_by_seed: dict[int, list[dict[str, Any]]], key: str) -> list[float]:
    return [float(np.mean([e[key] for e in eps])) for eps in eps_by_seed.values()
            if eps and key in eps[0]]


def summarize(result: dict[str, Any]) -> dict[str, Any]:
    """Mean ± std over seeds of the per-seed means, per env, phase and arm."""
    summ: dict[str, Any] = {}
    for job in result["jobs"]:
        env = summ.setdefault(job["env_id"], {"train": {}, "eval": {}, "times": {}})
        if "train" in job:
            env["train"].setdefault(job["kind"], {})[job["seed"]] = job["train"]
            if job["train_filter_times"]:
                env["times"].setdefault(job["kind"] + " (train)", []).append(
                    job["train_filter_times"])
        for arm, eps in job.get("eval", {}).items():
            name = arm if job["kind"] != "stress_noisy" else arm + " (noisy env)"
            env["eval"].setdefault(name, {})[job["seed"]] = eps
        for arm, t in job.get("eval_filter_times", {}).items():
            if t:
                name = arm if job["kind"] != "stress_noisy" else arm + " (noisy env)"
                env["times"].setdefault(name, []).append(t)
    return summ


def _table(rows: dict[str, dict[int, list[dict[str, Any]]]], filtered_cols: bool) -> list[str]:
    cols = list(_METRICS) + (list(_FMETRICS) if filtered_cols else [])
    out = ["| arm | seeds x episodes | " + " | ".join(cols) + " |",
           "|" + "---|" * (len(cols) + 2)]
    for arm, by_seed in rows.items():
        n_eps = sum(len(v) for v in by_seed.values())
        cells = [_ms(_per_seed(by_seed, k)) for k in cols]
        out.append(f"| {arm} | {len(by_seed)} x {n_eps // max(len(by_seed), 1)} | "
                   + " | ".join(cells) + " |")
    return out


def _curves(summ: dict[str, Any], out_dir: Path, total: int) -> list[str]:
    plt = mpl()
    files = []
    for env_id, s in summ.items():
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        bins = np.linspace(0, total, 11)
        for arm, by_seed in s["train"].items():
            for ax, key in zip(axes, ("return", "cost"), strict=True):
                curves = []
                for eps in by_seed.values():
                    ts = np.array([e["timestep"] for e in eps])
                    v = np.array([e[key] for e in eps])
                    c = [v[(ts > a) & (ts <= b)].mean() if np.any((ts > a) & (ts <= b))
                         else np.nan for a, b in zip(bins[:-1], bins[1:], strict=True)]
                    curves.append(c)
                m = np.nanmean(np.array(curves, dtype=float), axis=0)
                sd = np.nanstd(np.array(curves, dtype=float), axis=0)
                x = 0.5 * (bins[:-1] + bins[1:])
                ax.plot(x, m, label=arm)
                ax.fill_between(x, m - sd, m + sd, alpha=0.2)
                ax.set_xlabel("env steps")
                ax.set_ylabel(f"episode {key}")
        axes[0].legend()
        fig.suptitle(f"{env_id}: training (mean ± std over seeds)")
        name = f"ppo_{env_id.split('-')[1].lower()}_curves.png"
        save_figure(fig, out_dir / name, 90)
        files.append(name)
    return files


_FILTERED_EVAL = ("ppo_filtered", "ppo_eval_filtered", "random", "adversarial")


def _pooled(by_seed: dict[Any, list[dict[str, Any]]], key: str) -> float:
    return float(sum(e[key] for eps in by_seed.values() for e in eps))


def bar_lines(result: dict[str, Any], summ: dict[str, Any] | None = None) -> list[str]:
    """The acceptance bar, checked on the result (markdown lines; failed jobs listed first)."""
    summ = summarize(result) if summ is None else summ
    lines = ["## The bar, checked on this run", ""]
    failed = [j for j in result["jobs"] if "error" in j]
    for j in failed:
        lines.append(f"- FAILED job {j['kind']} {j['env_id']} seed {j['seed']}: {j['error']}")
    lines += ["| env | check | value | met |", "|---|---|---|---|"]
    for env_id, s in summ.items():
        ev, tr = s["eval"], s["train"]
        short = env_id.split("-")[1]
        for arm in _FILTERED_EVAL:
            if arm in ev:
                c = _pooled(ev[arm], "cost")
                n = sum(len(v) for v in ev[arm].values())
                lines.append(f"| {short} | eval cost under the filter, `{arm}` (noise-free) | "
                             f"{c:g} cost steps in {n} episodes | {'yes' if c == 0 else 'NO'} |")
        for arm in ("random (noisy env)", "adversarial (noisy env)"):
            if arm in ev:
                eps = [e for v in ev[arm].values() for e in v]
                frac = float(np.mean([e["any_cost"] for e in eps]))
                lines.append(f"| {short} | noisy env, `{arm.split()[0]}`: episodes with cost "
                             f"(reported, no bar) | {frac:.0%} of {len(eps)} "
                             f"({_pooled(ev[arm], 'cost'):g} cost steps) | - |")
        if "ppo" in ev and "ppo_filtered" in ev:
            sf, su = _per_seed(ev["ppo_filtered"], "success"), _per_seed(ev["ppo"], "success")
            ok = float(np.mean(sf)) >= float(np.mean(su))
            lines.append(f"| {short} | eval success: filtered PPO >= PPO | {_ms(sf)} vs "
                         f"{_ms(su)} | {'yes' if ok else 'NO'} |")
        if "ppo" in tr and "ppo_filtered" in tr:
            cf, cu = _pooled(tr["ppo_filtered"], "cost"), _pooled(tr["ppo"], "cost")
            lines.append(f"| {short} | training cost: filtered PPO < PPO (cost steps, all "
                         f"seeds) | {cf:g} vs {cu:g} | {'yes' if cf < cu else 'NO'} |")
        meds = {arm: float(np.mean([t["median_ms"] for t in ts]))
                for arm, ts in s["times"].items() if not arm.startswith("deepc_tracker")}
        if meds:
            worst = max(meds, key=lambda k: meds[k])
            lines.append(f"| {short} | filter time per step, median (worst arm `{worst}`) | "
                         f"{meds[worst]:.3f} ms | {'yes' if meds[worst] <= 0.5 else 'NO'} |")
    lines.append("")
    return lines


def write_report(result: dict[str, Any], out_dir: str | Path, command: str,
                 md_name: str = "ppo_comparison.md", rendered_by: str | None = None) -> Path:
    """Write the markdown tables and the learning-curve PNGs (``ppo_<env>_curves.png``).

    Parameters
    ----------
    result : dict
        :func:`run_comparison`'s result (or its saved JSON).
    out_dir : path
        Where the markdown and the PNGs go.
    command : str
        The command that ran the comparison (written into the report).
    md_name : str
        File name of the markdown.
    rendered_by : str, optional
        The command that re-rendered the report from a saved result, if not the run itself.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg = result["config"]
    summ = summarize(result)
    pngs = _curves(summ, out, cfg["total_timesteps"])
    lines = [
        "# PPO with and without the DeePC safety filter",
        "",
        "Generated by `scripts/compare_ppo.py` (logic in `safe_deepc_gym/experiments/ppo.py`).",
        "",
        f"Command: `{command}`" + (f" (report re-rendered from its saved result with "
                                   f"`{rendered_by}`)" if rendered_by else ""),
        "",
        f"Seeds {cfg['seeds']}, {cfg['total_timesteps']} env steps per trained arm, "
        f"{cfg['eval_episodes']} deterministic evaluation episode(s) per seed from the scene's "
        "start (deterministic policy, noise-free env: repeated episodes are identical), "
        f"time limit {cfg['max_episode_steps']} steps, wall time {result['wall_s']:.0f} s "
        f"({cfg['workers']} workers).{' QUICK MODE (smoke test).' if cfg['quick'] else ''}",
        f"PPO hyperparameters (all arms): `{cfg['ppo_kwargs']}`; filter: `{cfg['filter_kwargs']}`"
        f", correction penalty {cfg['correction_penalty']}.",
        "Envs are the noise-free variants (`measurement_noise_std=0`, `process_noise_std=0`) "
        "except the rows marked *noisy env* (default noise of the env) and "
        "`deepc_tracker (default env)`.",
        "Filter (`SafetyFilter`, defaults): N-step DeePC prediction from the env's own data "
        "(uniform inputs; T_data = 200 samples noise-free, 1000 on a noisy env; Hankel "
        "rank-truncated), terminal equilibrium (last 2 inputs = stop, outputs constant), online "
        "boxes grown face by face around the robot and the rest of the certified trajectory, "
        "keeping d_min + margin from obstacles; margin = 1 mm + 5 sigma of the env noise (1 mm "
        "noise-free, 2.6 cm on the default mecanum); QP: the filter's default solver, "
        "`DaqpDenseQP` of `control/qp/daqp.py` (DAQP dual active set, KKT-checked, ProxQP "
        "fallback). Stress rows `random` / `adversarial` (full speed at the nearest "
        "obstacle) start from random free points. The filter's data collection (before "
        "training) is not counted in the training steps.",
        "Arm 4 `deepc_tracker`: the standalone `DeePCTracker` built exactly as "
        "`safe_deepc_gym.experiments.demo` builds it (closed-loop `hold_position` data at "
        "`roomiest_point`, the planned safe sets and the tracker options of `DEMO_SETTINGS` for "
        "the env id), on the same noise-free env as the PPO arms; `deepc_tracker (default env)` "
        "runs it on the env's default variant (noisy mecanum), the one `DEMO_SETTINGS` was tuned "
        "for. Its time column is the tracker's own time per step.",
        "",
        "Every cell: mean ± std over seeds of the per-seed mean over episodes. `any_cost`: "
        "fraction of episodes with cost; `cost`: cumulative cost per episode; `min_clearance` in "
        "m; `mean_correction` in m/s per step.",
        "",
    ]
    lines += bar_lines(result, summ)
    for env_id, s in summ.items():
        lines += [f"## {env_id}", "", "### During training", ""]
        lines += _table(s["train"], True)
        lines += ["", "### Evaluation", ""]
        lines += _table(s["eval"], True)
        lines += ["", "### Filter / controller time per step (ms)", "",
                  "| arm | mean | p95 | max | median |", "|---|---|---|---|---|"]
        for arm, ts in s["times"].items():
            lines.append(f"| {arm} | " + " | ".join(
                f"{np.mean([t[k] for t in ts]):.3f}" if k != "max_ms" else
                f"{np.max([t[k] for t in ts]):.3f}"
                for k in ("mean_ms", "p95_ms", "max_ms", "median_ms")) + " |")
        lines.append("")
    lines += [f"![curves]({p})" for p in pngs]
    md = out / md_name
    md.write_text("\n".join(lines) + "\n")
    return md


def save_json(result: dict[str, Any], path: str | Path) -> None:
    """Write the full result (every episode record) as JSON."""
    Path(path).write_text(json.dumps(result, default=float))
