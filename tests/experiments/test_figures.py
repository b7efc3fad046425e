"""Every figure of the repo labels its axes (with units), has a legend and a title (Agg, fast)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from safe_deepc_gym.envs.rendering import SceneRenderer  # noqa: E402
from safe_deepc_gym.experiments import figures  # noqa: E402
from safe_deepc_gym.experiments.demo import DemoResult  # noqa: E402
from safe_deepc_gym.experiments.reproduction import plots as repro  # noqa: E402
from safe_deepc_gym.planning import plan_safe_sets  # noqa: E402
from safe_deepc_gym.planning import plotting as pp  # noqa: E402
from safe_deepc_gym.scenes import get_scene  # noqa: E402


@pytest.fixture(scope="module")
def plan2d() -> Any:
    return plan_safe_sets("two_obstacles")


@pytest.fixture(scope="module")
def plan3d() -> Any:
    return plan_safe_sets("quadcopter_walls")


def _labels(fig: Any) -> set[str]:
    """Every legend entry of the figure (its axes' legends and figure legends)."""
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    legends += list(fig.legends)
    return {t.get_text() for lg in legends for t in lg.get_texts()}


def _check_axes(fig: Any, skip_off: bool = True) -> None:
    for ax in fig.axes:
        if skip_off and not ax.axison:
            continue
        xlabels = [a.get_xlabel() for a in ax.get_shared_x_axes().get_siblings(ax)]
        assert any(x.endswith("(m)") or "step" in x for x in xlabels), xlabels
        assert ax.get_ylabel(), ax
        assert "(" in ax.get_ylabel(), ax.get_ylabel()  # a unit
    assert any(ax.get_title() for ax in fig.axes) or fig.get_suptitle()


@pytest.mark.parametrize("fn", [pp.plot_search, pp.plot_samples, pp.plot_all_sets,
                                pp.plot_chain])
def test_planning_panels(plan2d: Any, fn: Any) -> None:
    fig, ax = plt.subplots()
    fn(ax, plan2d)
    _check_axes(fig)
    labels = _labels(fig)
    for mark in ("obstacles", "start", "target set", "workspace"):
        assert any(lab.startswith(mark) for lab in labels), (mark, labels)
    assert any("d_{min}" in lab for lab in labels)
    assert "A*" in ax.get_title() or "Algorithm" in ax.get_title()
    pp.figure_legend(fig)  # one legend for the figure, each mark once
    assert ax.get_legend() is None and len(fig.legends) == 1
    plt.close(fig)


def test_planning_3d_view(plan3d: Any) -> None:
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    pp.plot_chain_3d(ax, plan3d)
    assert (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()) == ("x (m)", "y (m)", "z (m)")
    assert "Algorithm 3" in ax.get_title() and "A*" in ax.get_title()
    assert {"start", "reference points", "obstacles (walls)"} <= _labels(fig)
    plt.close(fig)


def _demo_result(plan: Any, n_u: int) -> DemoResult:
    """A DemoResult with a straight trajectory through the references (figures only)."""
    refs = np.vstack([plan.scene.start, plan.references, plan.scene.target.center])
    t = np.linspace(0, 1, 60)[:, None]
    pos = np.vstack([a + t * (b - a) for a, b in zip(refs[:-1], refs[1:], strict=True)])
    rng = np.random.default_rng(0)
    u = rng.uniform(0.0, 1.0, (pos.shape[0] - 1, n_u))
    extra = {}
    if n_u == 4:  # the quadcopter's default: actions in [-1, 1]^4, the plant's thrusts in N
        u = 2.0 * u - 1.0
        extra["plant_inputs"] = 2.4525 * (u + 1.0) / 2
    return DemoResult(
        env_id="SafeDeePC-Test-v0", reached=True, steps=pos.shape[0] - 1,
        min_clearance=0.3, d_min=plan.scene.d_min, max_input_l1=1.0, input_bound_ok=True,
        solve_ms=np.zeros(1), fallbacks=0, offline_s={}, plan=plan, outputs=pos, inputs=u,
        plant_input_bounds=(np.zeros(n_u), np.full(n_u, 2.4525)) if n_u == 4 else None,
        **extra)


@pytest.mark.parametrize("dim", [2, 3])
def test_demo_figures(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, plan2d: Any,
                      plan3d: Any, dim: int) -> None:
    kept: list[Any] = []

    def keep(fig: Any, path: Path, dpi: int = 120) -> Path:
        kept.append(fig)
        return path

    monkeypatch.setattr(figures, "_save", keep)
    monkeypatch.setattr(figures, "save_figure", keep)
    plan, n_u = (plan2d, 2) if dim == 2 else (plan3d, 4)
    written = figures.write_figures(_demo_result(plan, n_u), tmp_path, range(dim))
    assert len(written) == 2 and len(kept) == 2
    traj, inputs = kept
    _check_axes(traj)
    labels = _labels(traj)
    for mark in ("obstacles", "start", "target set", "ring around the target",
                 "measured trajectory", "reference points"):
        assert any(lab.startswith(mark) for lab in labels), (mark, labels)
    assert any("d_{min}" in lab for lab in labels)
    title = traj.get_suptitle() if dim == 3 else traj.axes[0].get_title()
    assert "SafeDeePC-Test-v0" in title and plan.scene.name in title and "Algorithm 4" in title
    assert "cf. Fig" not in title
    if dim == 3:  # a 3-D view, not a projection
        assert traj.axes[0].name == "3d" and traj.axes[0].get_zlabel() == "z (m)"
        assert all("y-z section" in ax.get_title() for ax in traj.axes[1:])
    _check_axes(inputs)
    in_labels = _labels(inputs)
    assert any("U" in lab for lab in in_labels)
    if dim == 3:  # four thrusts in four colours, none the bounds' colour
        ax = inputs.axes[0]
        thrust = [ln.get_color() for ln in ax.get_lines() if ln.get_label().startswith("$T_")]
        bounds = [ln.get_color() for ln in ax.get_lines() if "bounds" in ln.get_label()]
        assert len(set(thrust)) == 4 and not set(thrust) & set(bounds)
        # the thrusts drawn are the plant's, in N (not the normalised actions)
        t1 = next(ln for ln in ax.get_lines() if ln.get_label() == "$T_1$")
        plant = 2.4525 * (_demo_result(plan, n_u).inputs[:, 0] + 1.0) / 2
        np.testing.assert_allclose(np.asarray(t1.get_ydata(), dtype=float), plant)
        assert ax.get_ylabel() == "rotor thrust (N)"
    for f in kept:
        plt.close(f)


def test_reproduction_scene_marks(plan2d: Any) -> None:
    fig, ax = plt.subplots()
    repro.draw_scene(ax, plan2d.scene)
    labels = {lab for lab in ax.get_legend_handles_labels()[1]}
    assert {"obstacles", "target set", "ring around the target"} <= labels
    assert any("d_{min}" in lab for lab in labels)
    plt.close(fig)


@pytest.mark.parametrize("name,footprint", [("mecanum_lab", (0.5, 0.4)),
                                            ("quadcopter_walls", None)])
def test_env_frames_have_a_legend(name: str, footprint: Any) -> None:
    r = SceneRenderer(get_scene(name), footprint_m=footprint)
    frame = r.draw([get_scene(name).start])
    assert frame is not None and frame.ndim == 3
    _check_axes(r.fig)
    labels = _labels(r.fig)
    assert {"obstacles", "target set", "start", "trajectory"} <= labels
    assert any("d_min" in lab for lab in labels)
    assert ("robot footprint (50 x 40 cm)" in labels) if footprint else ("robot" in labels)
    assert name in r.fig.get_suptitle()
    r.set_safe_sets([get_scene(name).target])
    assert "safe sets" in _labels(r.fig)
    r.close()
