"""Quick, small Table 1 runs (four methods) and the J_p bound."""

from __future__ import annotations

import numpy as np
import pytest

from safe_deepc_gym.experiments.reproduction import (
    METHODS,
    PAPER_TABLE1,
    TABLE1_WEIGHTS,
    bar_check,
    jp_lower_bound,
    plot_fig11,
    plot_fig12,
    run_table1,
    table1_markdown,
)


@pytest.mark.long(5)
def test_quick_table1_run_has_four_methods(tmp_path) -> None:
    res = run_table1(seed=0, max_steps=80)
    rows = res.rows()
    assert [r["method"] for r in rows] == list(METHODS) and len(rows) == 4
    md = table1_markdown(res)
    lines = md.strip().splitlines()
    assert all(m in lines[0] for m in METHODS)
    assert len(lines) == 2 + 7  # header, separator, seven quantities (J_p twice)
    assert f"{PAPER_TABLE1['Algorithm 4'][0]:.3f}" in md
    assert "dt * J_p" in md
    assert res.settings["set_shape"] == "homothety"
    assert res.settings["alg4_weights"] == TABLE1_WEIGHTS
    alg4 = res.runs["Algorithm 4"]
    # Algorithm 4 never leaves the safe sets: clearance >= d_min at every step, and it arrives
    assert alg4.reached and alg4.min_clearance >= res.scene.d_min - 1e-9
    # the homothetic chain is passed at about one set per step
    assert alg4.extras["steps_with_switch"] >= 1
    assert alg4.steps * alg4.extras["max_sets_advanced_per_step"] >= res.settings["n_sets"] - 1
    assert 0 < alg4.extras["mean_reference_spacing_m"] < alg4.extras["planned_path_length_m"]
    lb = res.settings["jp_lower_bound"]
    for r in res.runs.values():
        assert r.steps > 0 and np.isfinite(r.cost)
        assert np.all(np.abs(r.inputs).sum(axis=1) <= 1.0 + 1e-6)
        assert r.cost_dt == pytest.approx(0.1 * r.cost)
        if r.reached:
            assert r.cost >= lb
    assert res.runs["MIP-based DeePC"].extras["waypoint_min_clearance"] >= res.scene.d_min - 1e-6
    assert len(bar_check(res)) == 4
    assert plot_fig11(res, tmp_path / "f11.png").stat().st_size > 0
    assert plot_fig12(res, tmp_path / "f12.png").stat().st_size > 0


def test_unknown_method_raises() -> None:
    with pytest.raises(ValueError, match="unknown methods"):
        run_table1(methods=("RL",))


def test_jp_lower_bound_values_and_validation() -> None:
    # one step of 0.1 m from 0.25 m away: 30 * (0.15^2 + 0.05^2)
    assert jp_lower_bound([0.0, 0.0], [0.25, 0.0]) == pytest.approx(30 * (0.15**2 + 0.05**2))
    lb = jp_lower_bound([0.05, 0.15], [1.4, 0.8])
    # above the first summand, far above the paper's 42-48: the literal formula cannot give those
    assert lb > 30 * (np.hypot(1.35, 0.65) - 0.1) ** 2 > 48.29
    assert 0.1 * lb < min(v[4] for v in PAPER_TABLE1.values())
    with pytest.raises(ValueError, match="step must be > 0"):
        jp_lower_bound([0, 0], [1, 1], step=0.0)
