"""Seeded closed loops of the tracker and the shield, flattened to arrays (hot-path reference).

``tests/control/test_hot_path_reference.py`` compares these runs bit for bit with the record in
``tests/control/data/hot_path_reference.npz``, made by this module on the code before the hot
path was optimised (main at e8e0176: ``PYTHONPATH=/path/to/that/checkout python
tests/control/hot_path_cases.py`` from outside the worktree rewrites it; on the current code only
when a change of the arithmetic is intended). Every applied input, every value of the tracker's
:class:`~safe_deepc_gym.control.diagnostics.StepDiagnostics` except the wall times, the tracker's
counters, and the shield's ``info["safety_filter"]`` records are kept. The comparison is exact
only on the platform of the record (``fingerprint``): another BLAS kernel may round otherwise.
"""

from __future__ import annotations

import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

from tracker_cases import L1, point_data, three_boxes  # noqa: E402

REFERENCE = HERE / "data" / "hot_path_reference.npz"
_NONE = "<None>"
#: scalar fields of StepDiagnostics (the wall times are left out)
SCALARS = ("t", "active_set", "switched", "outside_set", "objective", "primal_residual",
           "iterations", "sigma_norm", "ini_residual", "stalled")
STRINGS = ("status", "fallback", "certificate")
ARRAYS = ("action", "predicted_inputs", "predicted_outputs", "betas")


def fingerprint() -> str:
    """What decides the rounding: CPU, numpy and its BLAS, the solvers."""
    import daqp  # noqa: F401
    import proxsuite

    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
    from importlib.metadata import version

    return (f"{platform.machine()} | {cpu} | numpy {np.__version__} | blas {blas.get('name')} "
            f"{blas.get('version')} | daqp {version('daqp')} | proxsuite {proxsuite.__version__}")


def _stack(rows: list[Any]) -> np.ndarray:
    """Arrays of one shape (None as NaN rows of the first array's shape)."""
    shape = next((np.shape(r) for r in rows if r is not None), (0,))
    return np.array([np.full(shape, np.nan) if r is None else np.asarray(r, dtype=np.float64)
                     for r in rows])


def flatten_diagnostics(prefix: str, diags: list[Any], stats: dict[str, int]
                        ) -> dict[str, np.ndarray]:
    """The tracker's per-step records as arrays (every lazy value formed)."""
    out: dict[str, np.ndarray] = {}
    for f in SCALARS:
        out[f"{prefix}/{f}"] = np.array([float(getattr(d, f)) for d in diags])
    for f in STRINGS:
        out[f"{prefix}/{f}"] = np.array([_NONE if getattr(d, f) is None else str(getattr(d, f))
                                         for d in diags])
    for f in ARRAYS:
        vals = [getattr(d, f) for d in diags]
        out[f"{prefix}/{f}"] = _stack(vals)
        out[f"{prefix}/{f}_present"] = np.array([v is not None for v in vals])
    out[f"{prefix}/stats"] = np.array([stats[k] for k in sorted(stats)], dtype=np.int64)
    out[f"{prefix}/stats_keys"] = np.array(sorted(stats))
    return out


def point_episode(steps: int = 120, noise: float = 2e-3, **kw: Any) -> tuple[Any, list[Any]]:
    """The point robot through three boxes with seeded output noise; ``predict`` only."""
    from safe_deepc_gym.control import DeePCTracker

    tr = DeePCTracker(point_data(), three_boxes(), T_ini=3, N=8, input_set=L1, n_x=2, **kw)
    rng = np.random.default_rng(7)
    x = np.zeros(2)
    for k in range(steps):
        y = x + noise * rng.standard_normal(2)
        if k == 40:
            y = y + np.array([0.0, 0.25])  # a disturbance: outside the active set
        a, _ = tr.predict(None, output=y)
        x = x + 0.1 * np.asarray(a)
    return tr, tr.diagnostics


def tracker_runs() -> dict[str, np.ndarray]:
    """The tracker cases: point robot ROPT/OPT/detailed/lookahead/budget, the mecanum demo."""
    import warnings

    out: dict[str, np.ndarray] = {}
    cases: dict[str, dict[str, Any]] = {
        "point_ropt": {},
        "point_opt_detailed": {"robust": False, "detailed_diagnostics": True, "Q": 1.0,
                               "R": 0.1},
        "point_lookahead_detailed": {"lookahead": 0.2, "Q": 1.0, "R": 0.1,
                                     "detailed_diagnostics": True},
        "point_budget": {"time_budget_s": 1e-9, "solver_options": {"iter_limit": 3}},
    }
    # not solver="proxsuite": ProxQP's last bits depend on the memory alignment of the arrays
    # it is given (a few extra allocations before a run change its answers), so no record can
    # pin them; DAQP's and numpy's results depend on the values alone
    for name, kw in cases.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            tr, diags = point_episode(**kw)
        out.update(flatten_diagnostics(f"tracker/{name}", diags, tr.stats))
    out.update(mecanum_run())
    return out


def mecanum_run(steps: int = 160) -> dict[str, np.ndarray]:
    """``DeePCTracker.from_env`` on the mecanum (5 mm noise), one seeded episode with observe."""
    import gymnasium as gym

    import safe_deepc_gym.envs  # noqa: F401
    from safe_deepc_gym.control import DeePCTracker

    env = gym.make("SafeDeePC-Mecanum-v0")
    tr = DeePCTracker.from_env(env, seed=0)
    obs, info = env.reset(seed=0)
    tr.reset()
    outs = []
    for _ in range(steps):
        u, _ = tr.predict(obs, output=info["output"])
        obs, _r, term, trunc, info = env.step(u)
        tr.observe(info["applied_action"], info["output"])
        outs.append(np.asarray(info["output"], dtype=np.float64))
        if term or trunc or info.get("is_success"):
            break
    env.close()
    res = flatten_diagnostics("tracker/mecanum_from_env", tr.diagnostics, tr.stats)
    res["tracker/mecanum_from_env/outputs"] = np.array(outs)
    return res


def shield_runs(steps: int = 120) -> dict[str, np.ndarray]:
    """``SafetyFilter(env)`` defaults on the mecanum, noise-free and 5 mm, three agents."""
    import gymnasium as gym

    import safe_deepc_gym.envs  # noqa: F401
    from safe_deepc_gym.experiments.monte_carlo_runs import agent_action
    from safe_deepc_gym.wrappers import SafetyFilter

    out: dict[str, np.ndarray] = {}
    for noise in (0.0, 0.005):
        shield = SafetyFilter(gym.make("SafeDeePC-Mecanum-v0", measurement_noise_std=noise))
        for agent in ("random", "goal", "adversarial"):
            rng = np.random.default_rng(3)
            _, info = shield.reset(seed=3, options={"random_start": True})
            recs, outs = [], []
            for _ in range(steps):
                a = agent_action(agent, shield, rng, info, None)
                _, _, term, trunc, info = shield.step(a)
                recs.append(info["safety_filter"])
                outs.append(np.asarray(info["output"], dtype=np.float64))
                if term or trunc:
                    _, info = shield.reset(seed=int(rng.integers(1 << 30)),
                                           options={"random_start": True})
            p = f"shield/{noise}/{agent}"
            for f in ("proposed", "applied"):
                out[f"{p}/{f}"] = _stack([r[f] for r in recs])
            hs = [np.zeros(0) if r["safe_set_h"] is None else r["safe_set_h"] for r in recs]
            out[f"{p}/safe_set_h"] = np.concatenate(hs)
            out[f"{p}/safe_set_h_len"] = np.array([h.size for h in hs])
            out[f"{p}/correction"] = np.array([r["correction"] for r in recs])
            out[f"{p}/intervened"] = np.array([r["intervened"] for r in recs])
            for f in ("status", "fallback", "active_set"):
                out[f"{p}/{f}"] = np.array([_NONE if r[f] is None else str(r[f]) for r in recs])
            out[f"{p}/outputs"] = np.array(outs)
        out[f"shield/{noise}/stats"] = np.array([shield.stats[k] for k in sorted(shield.stats)
                                                 if k not in _LATER_COUNTERS])
        shield.close()
    return out


#: Counters the shield gained after the record was made (their steps are in the record's
#: other arrays: a band exit would change the sets and the switch count).
_LATER_COUNTERS = frozenset({"band_exits"})


def record(path: Path = REFERENCE) -> None:
    """Write the reference record (the runs of this module and the fingerprint)."""
    arrays = {**tracker_runs(), **shield_runs()}
    arrays["fingerprint"] = np.array(fingerprint())
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)


if __name__ == "__main__":
    record()
    print(f"wrote {REFERENCE}")
