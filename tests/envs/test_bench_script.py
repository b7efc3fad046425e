from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "bench_envs.py"


@pytest.mark.long(4)  # in a subprocess
def test_bench_envs_smoke():
    args = ["--steps", "200", "--vec-steps", "5", "--repeats", "1", "--frames", "2"]
    # the timeout only guards against a hang (as in tests/test_cli.py): the script took 15 s of
    # wall time for 5 s of CPU on a loaded machine, where 120 s was within reach
    out = subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert set(result) >= {
        "single_env_steps_per_s",
        "make_vec8_env_steps_per_s",
        "render_rgb_array_ms_per_frame",
    }
    assert len(result["single_env_steps_per_s"]) == 4
    assert all(v > 0 for v in result["single_env_steps_per_s"].values())
