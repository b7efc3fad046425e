"""The command line's conventions: ``--version`` and ``python -m safe_deepc_gym``."""

from __future__ import annotations

import subprocess
import sys

import pytest

import safe_deepc_gym
from safe_deepc_gym.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    assert capsys.readouterr().out.strip() == f"safe-deepc {safe_deepc_gym.__version__}"


def test_python_dash_m_runs_the_cli() -> None:
    r = subprocess.run([sys.executable, "-m", "safe_deepc_gym", "scenes"], capture_output=True,
                       text=True, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    assert "mecanum_lab" in r.stdout
