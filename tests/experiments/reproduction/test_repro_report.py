"""The reproduction document: its template blocks and a render of a short run."""

from __future__ import annotations

import re
from pathlib import Path

from safe_deepc_gym.experiments.reproduction import render_document, run_table1
from safe_deepc_gym.experiments.reproduction import report as report_module
from safe_deepc_gym.experiments.reproduction.report import templates


def test_every_block_used_exists_and_every_block_is_used() -> None:
    source = Path(report_module.__file__).read_text()
    used = set(re.findall(r'_(?:fill|join)\(\s*"([a-z0-9_]+)"', source))
    assert used == set(templates())


def test_render_of_a_short_run_fills_every_field(tmp_path: Path) -> None:
    table = run_table1(seed=0, max_steps=30, methods=("Algorithm 4", "MPC"))
    figs = {"fig11": tmp_path / "figures" / "f11.png", "fig12": tmp_path / "figures" / "f12.png"}
    record = {"seed": 0, "wall_time_s": 1.0, "table1_variants": [], "scene_failures": {},
              "machine": {"cpu": "cpu", "python": "3", "numpy": "2", "scipy": "1",
                          "highspy": "1", "proxsuite": "0"}}
    md = render_document(table, [], figs, record, tmp_path / "reproduction.md", "cmd")
    assert md.startswith("# Reproduction of the paper's numerical results\n")
    assert "(figures/f11.png)" in md and "daqp ?;" in md
    assert "### The bar for Algorithm 4's row" in md and "**MPC clearance.**" in md
    assert "MIP-based DeePC clearance" not in md
    assert not re.search(r"\{[a-z_0-9]+(:[^}]*)?\}", md)  # no unfilled field
