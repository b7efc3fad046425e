"""A quick, small reproduction run: four methods, a table, figures."""

from __future__ import annotations

import numpy as np

from safe_deepc_gym.experiments.reproduction import (
    METHODS,
    PAPER_TABLE1,
    bar_check,
    plot_fig11,
    plot_fig12,
    run_table1,
    table1_markdown,
)


def test_quick_table1_run_has_four_methods(tmp_path) -> None:
    res = run_table1(seed=0, max_steps=80)
    rows = res.rows()
    assert [r["method"] for r in rows] == list(METHODS) and len(rows) == 4
    md = table1_markdown(res)
    lines = md.strip().splitlines()
    assert all(m in lines[0] for m in METHODS)
    assert len(lines) == 2 + 6  # header, separator, six quantities
    assert f"{PAPER_TABLE1['Algorithm 4'][0]:.3f}" in md
    alg4 = res.runs["Algorithm 4"]
    # Algorithm 4 never leaves the safe sets: clearance >= d_min at every step
    assert alg4.min_clearance >= res.scene.d_min - 1e-9
    for r in res.runs.values():
        assert r.steps > 0 and np.isfinite(r.cost)
        assert np.all(np.abs(r.inputs).sum(axis=1) <= 1.0 + 1e-6)
    assert res.runs["MIP-based DeePC"].extras["waypoint_min_clearance"] >= res.scene.d_min - 1e-6
    assert len(bar_check(res)) == 4
    assert plot_fig11(res, tmp_path / "f11.png").stat().st_size > 0
    assert plot_fig12(res, tmp_path / "f12.png").stat().st_size > 0


def test_unknown_method_raises() -> None:
    import pytest

    with pytest.raises(ValueError, match="unknown methods"):
        run_table1(methods=("RL",))
