"""The main job: Algorithm 4 end to end on one environment.

1. collect one persistently exciting input-output trajectory through the env (no model);
2. plan the chain of safe sets offline (Algorithms 1-3);
3. track it online with (robust) DeePC and set contraction, measuring clearance and inputs;
4. write the equivalents of Figs. 14-15 (trajectory over the sets; inputs and ``|v_x| + |v_y|``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from ..control import DeePCTracker
from ..data import collect_data
from ..planning import SafeSetPlan, plan_safe_sets

FloatArray = NDArray[np.float64]

#: Settings per environment id: data length and DeePC horizons from the paper.
#: Mecanum: Sec. 7.3 (T_ini = 20, N = 10, T = 200, robust). Quadcopter: Sec. 6.1 (T_ini = 10,
#: N = 10, T = 246). Workspace2D: Example 2.3 (point robot, noise-free, non-robust).
DEMO_SETTINGS: dict[str, dict[str, Any]] = {
    "SafeDeePC-Mecanum-v0": dict(T=200, T_ini=20, N=10, robust=True, max_steps=600),
    "SafeDeePC-Workspace2D-v0": dict(T=200, T_ini=4, N=10, robust=False, max_steps=800),
    "SafeDeePC-Quadcopter-v0": dict(T=246, T_ini=10, N=10, robust=True, max_steps=3000),
}


@dataclass
class DemoResult:
    """What a demo run measured."""

    env_id: str
    reached: bool
    steps: int
    min_clearance: float
    d_min: float
    max_input_l1: float
    input_bound_ok: bool
    solve_ms: FloatArray
    fallbacks: int
    offline_s: dict[str, float]
    plan: SafeSetPlan
    outputs: FloatArray
    inputs: FloatArray
    figures: list[str] = field(default_factory=list)

    @property
    def safe(self) -> bool:
        """Clearance at least ``d_min`` at every step and every input in ``U``."""
        return bool(self.min_clearance >= self.d_min - 1e-9 and self.input_bound_ok)

    def summary(self) -> dict[str, Any]:
        """JSON-safe summary."""
        return {
            "env_id": self.env_id,
            "reached": self.reached,
            "steps": self.steps,
            "min_clearance_m": round(self.min_clearance, 4),
            "d_min_m": self.d_min,
            "max_abs_vx_plus_abs_vy": round(self.max_input_l1, 4),
            "inputs_in_U": self.input_bound_ok,
            "solve_ms_median": round(float(np.median(self.solve_ms)), 4),
            "solve_ms_p95": round(float(np.percentile(self.solve_ms, 95)), 4),
            "fallbacks": self.fallbacks,
            "n_safe_sets": len(self.plan.sets),
            "offline_s": {k: round(v, 4) for k, v in self.offline_s.items()},
            "figures": self.figures,
        }

    def report(self) -> str:
        """Human-readable summary."""
        s = self.summary()
        lines = [
            f"{self.env_id}: {'reached the target' if self.reached else 'did NOT reach the target'}"
            f" in {self.steps} steps",
            f"  minimum clearance {s['min_clearance_m']} m (d_min {self.d_min} m)"
            f" -> {'safe' if self.min_clearance >= self.d_min - 1e-9 else 'UNSAFE'}",
            f"  max |v_x|+|v_y| {s['max_abs_vx_plus_abs_vy']} (bound 1), inputs in U: "
            f"{self.input_bound_ok}",
            f"  DeePC solve time median {s['solve_ms_median']} ms, p95 {s['solve_ms_p95']} ms,"
            f" fallbacks {self.fallbacks}",
            f"  offline: {s['offline_s']}  ({s['n_safe_sets']} safe sets)",
        ]
        lines += [f"  wrote {f}" for f in self.figures]
        return "\n".join(lines)


def run_demo(
    env_id: str = "SafeDeePC-Mecanum-v0",
    *,
    seed: int = 0,
    out_dir: str | Path | None = "demo_output",
    gif: bool = False,
) -> DemoResult:
    """Run Algorithm 4 on ``env_id`` and return what was measured.

    Parameters
    ----------
    env_id : str
        A registered ``SafeDeePC-*`` id.
    seed : int
        Seeds data collection, the env's noise and the planner.
    out_dir : path or None
        Where the figures go; ``None`` writes nothing.
    gif : bool
        Also write ``trajectory.gif`` from the env's ``rgb_array`` frames.
    """
    if env_id not in DEMO_SETTINGS:
        raise ValueError(f"no demo settings for {env_id!r}; choose one of {sorted(DEMO_SETTINGS)}")
    cfg = DEMO_SETTINGS[env_id]
    render_mode = "rgb_array" if gif else None
    env = gym.make(env_id, render_mode=render_mode, max_episode_steps=cfg["max_steps"])
    base = env.unwrapped
    scene = base.scene

    t0 = time.perf_counter()
    anchor = roomiest_point(scene)
    data = collect_data(
        env,
        cfg["T"],
        seed=seed,
        pre_controller=hold_position(anchor, base.output_indices),
        dither=cfg.get("dither", 1.0),
        reset_options={"start": anchor},
    )
    t_data = time.perf_counter() - t0
    t0 = time.perf_counter()
    plan = plan_safe_sets(scene, seed=seed)
    t_plan = time.perf_counter() - t0
    report = plan.verify()
    if not report.ok:
        raise ValueError(f"the planned safe sets failed verification: {report.failures}")
    tracker = DeePCTracker(
        data,
        plan,
        T_ini=cfg["T_ini"],
        N=cfg["N"],
        robust=cfg["robust"],
        input_set=base.input_set,
        output_indices=base.output_indices,
    )
    if render_mode is not None:
        base.set_safe_sets(plan.sets)

    obs, info = env.reset(seed=seed)
    tracker.reset()
    ys = [np.asarray(info["output"], dtype=np.float64)]
    us: list[FloatArray] = []
    clear = [float(info["clearance"])]
    frames = [env.render()] if render_mode else []
    solve_ms: list[float] = []
    reached = bool(info.get("is_success", False))
    while not reached:
        action, _ = tracker.predict(obs, output=info["output"])
        obs, _, terminated, truncated, info = env.step(action)
        applied = np.asarray(info.get("applied_action", action), dtype=np.float64)
        tracker.observe(applied, info["output"])
        diag = tracker.last_diagnostics
        solve_ms.append(1e3 * float(diag.solve_time))
        us.append(applied)
        ys.append(np.asarray(info["output"], dtype=np.float64))
        clear.append(float(info["clearance"]))
        if render_mode:
            frames.append(env.render())
        reached = bool(info.get("is_success", False))
        if terminated or truncated:
            break
    env.close()

    inputs = np.array(us) if us else np.zeros((0, data.n_u))
    outputs = np.array(ys)
    in_u = bool(np.all(inputs @ base.input_set.A.T <= base.input_set.b + 1e-9)) if len(us) else True
    l1 = float(np.max(np.abs(inputs[:, :2]).sum(axis=1))) if len(us) else 0.0
    result = DemoResult(
        env_id=env_id,
        reached=reached,
        steps=len(us),
        min_clearance=float(np.min(clear)),
        d_min=scene.d_min,
        max_input_l1=l1,
        input_bound_ok=in_u,
        solve_ms=np.array(solve_ms) if solve_ms else np.zeros(1),
        fallbacks=int(tracker.stats["fallback_shifted"] + tracker.stats["fallback_stop"]),
        offline_s={"data": t_data, "plan": t_plan},
        plan=plan,
        outputs=outputs,
        inputs=inputs,
    )
    if out_dir is not None:
        result.figures = write_figures(result, Path(out_dir), base.output_indices, frames)
    return result


def roomiest_point(scene: Any, n_grid: int = 60) -> FloatArray:
    """The grid point farthest from every obstacle and from the workspace boundary.

    Data are collected there, so that an excited robot has the most room around it.
    """
    lo, hi = scene.workspace.bounds
    axes = [np.linspace(lo[i], hi[i], n_grid) for i in range(scene.dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
    wall = np.min(np.minimum(pts - lo, hi - pts), axis=1)
    room = np.minimum(scene.clearance(pts) - scene.d_min, wall)
    return np.asarray(pts[int(np.argmax(room))], dtype=np.float64)


def hold_position(anchor: FloatArray, output_indices: Any, gain: float = 1.0) -> Any:
    """A model-free proportional pull back to ``anchor`` (closed-loop data collection).

    The recorded (applied) inputs are the feedback plus the excitation, so the data stay
    persistently exciting while the robot stays near where the experiment began, as a lab
    operator would keep it with a joystick.
    """
    idx = list(output_indices)
    a = np.asarray(anchor, dtype=np.float64)

    def controller(y: FloatArray) -> FloatArray:
        return gain * (a - np.asarray(y, dtype=np.float64)[idx])

    return controller


def write_figures(
    result: DemoResult, out: Path, output_indices: Any, frames: list[Any] | None = None
) -> list[str]:
    """Write the equivalents of Figs. 14-15 (and a GIF when frames are given)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    out.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    pos = result.outputs[:, list(output_indices)]
    scene = result.plan.scene
    dims = (0, 1)

    fig, ax = plt.subplots(figsize=(8, 4) if scene.dim == 2 else (10, 3.5))
    lo, hi = scene.workspace.bounds
    for o in scene.obstacles:
        ax.add_patch(Polygon(_proj(o, dims), closed=True, color="0.6"))
    for k, s in enumerate(result.plan.sets[:-1]):
        ax.add_patch(Polygon(_proj(s, dims), closed=True, fill=False, ec="tab:blue", lw=0.8,
                             alpha=0.8, label="safe sets" if k == 0 else None))
    ax.add_patch(Polygon(_proj(scene.target, dims), closed=True, color="tab:red", label="target"))
    refs = np.asarray(result.plan.references)
    if refs.size:
        ax.plot(refs[:, dims[0]], refs[:, dims[1]], "*", color="tab:orange", ms=8,
                label="reference points")
    ax.plot(pos[:, dims[0]], pos[:, dims[1]], "-*", color="tab:blue", ms=3, lw=1,
            label="trajectory")
    ax.plot(*scene.start[list(dims)], "o", color="tab:green", label="start")
    ax.set_xlim(lo[dims[0]], hi[dims[0]])
    ax.set_ylim(lo[dims[1]], hi[dims[1]])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{result.env_id}: trajectory over the safe sets (cf. Fig. 14)")
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    p = out / "trajectory.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    written.append(str(p))

    if result.inputs.shape[0] and result.inputs.shape[1] == 2:
        fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
        t = np.arange(result.inputs.shape[0])
        axs[0].step(t, result.inputs[:, 0], where="post")
        axs[0].set_ylabel("$v_x$ (m/s)")
        axs[1].step(t, result.inputs[:, 1], where="post")
        axs[1].set_ylabel("$v_y$ (m/s)")
        axs[2].step(t, np.abs(result.inputs).sum(axis=1), where="post", label="$|v_x|+|v_y|$")
        axs[2].axhline(1.0, color="tab:green", label="bound")
        axs[2].set_ylabel("$|v_x|+|v_y|$")
        axs[2].set_xlabel("step")
        axs[2].legend(fontsize=7)
        axs[0].set_title("Inputs and the constraint (cf. Fig. 15)")
        fig.tight_layout()
        p = out / "inputs.png"
        fig.savefig(p, dpi=120)
        plt.close(fig)
        written.append(str(p))

    if frames:
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames[::2] if f is not None]
        if imgs:
            p = out / "trajectory.gif"
            imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=50, loop=0)
            written.append(str(p))
    return written


def _proj(poly: Any, dims: tuple[int, int]) -> FloatArray:
    V = poly.vertices()[:, list(dims)]
    if V.shape[0] > 2:
        from scipy.spatial import ConvexHull

        V = V[ConvexHull(V).vertices]
    return V
