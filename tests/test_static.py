"""Static checks as tests: ruff (lint + numpy docstrings) and mypy over the package and scripts."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(importlib.util.find_spec("ruff") is None, reason="ruff not installed")
def test_ruff_clean() -> None:
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "safe_deepc_gym", "scripts",
                        "tests"], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.long(35)  # a cold mypy (a fresh clone): 30-40 s of CPU
@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy not installed")
def test_mypy_clean() -> None:
    r = subprocess.run([sys.executable, "-m", "mypy", "safe_deepc_gym", "scripts"], cwd=ROOT,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
