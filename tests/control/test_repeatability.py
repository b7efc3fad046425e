"""A seeded closed loop with the default solver is the same bits in two fresh processes.

(ProxQP is not: ``scripts/check_repeatability.py`` and docs/online.md, "Repeatability".)
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "check_repeatability.py"


@pytest.mark.parametrize("solver", ["daqp", "active_set"])
def test_the_inputs_are_the_same_bits_in_two_processes(solver: str) -> None:
    run = [sys.executable, str(SCRIPT), "--child", solver, "--steps", "20"]
    first, second = (subprocess.run(run, check=True, capture_output=True, text=True).stdout
                     for _ in range(2))
    assert first.count(",") > 40 and first == second
