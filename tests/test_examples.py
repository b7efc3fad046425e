"""Every script of examples/ runs in its quick setting and prints what it claims.

The examples are loaded as modules and their ``main(argv)`` called in this process (shared
imports keep it fast); each returns the summary it prints as JSON.
"""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _run(name, argv, capsys):
    spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    try:
        spec.loader.exec_module(module)
        result = module.main(argv)
    finally:
        sys.modules.pop(spec.name, None)
    printed = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line]
    return result, printed


def test_make_env(capsys):
    result, printed = _run("make_env", ["--steps", "30"], capsys)
    assert printed == result
    assert [r["env_id"] for r in result] == [
        "SafeDeePC-Workspace2D-v0", "SafeDeePC-Mecanum-v0", "SafeDeePC-Quadcopter-v0"]
    assert [(r["n_u"], r["n_y"], r["scene_dim"]) for r in result] == [(2, 2, 2), (2, 2, 2),
                                                                      (4, 12, 3)]
    assert all(r["steps"] == 30 and r["d_min"] > 0 for r in result)


def test_plan_and_track(capsys):
    result, printed = _run("plan_and_track", ["--quick"], capsys)
    assert printed == [json.loads(json.dumps(result, default=str))]
    assert result["env_id"] == "SafeDeePC-Workspace2D-v0" and result["noise_m"] == 0.0
    assert result["reached"] and result["plan_verified"]
    assert result["min_clearance_m"] >= result["d_min_m"]
    assert 0 < result["steps"] < 500 and result["n_sets"] >= 2
    assert result["autoconf"]["T"] >= 100


def test_shield_random_agent(capsys):
    result, printed = _run("shield_random_agent", ["--quick"], capsys)
    assert printed == [result]
    assert result["steps"] == 200
    assert result["unshielded"]["cost_steps"] > 0            # the agent alone is unsafe
    assert result["shielded"]["cost_steps"] == 0             # behind the shield it is not
    assert result["shielded"]["interventions"] > 0
    assert result["shielded"]["min_clearance_m"] >= result["d_min_m"]


@pytest.mark.long(3)
def test_shield_ppo(capsys):
    pytest.importorskip("stable_baselines3")
    result, printed = _run("shield_ppo", ["--quick"], capsys)
    assert printed == [result]
    for arm in ("unshielded", "shielded"):
        assert result[arm]["training_steps"] == 512
    assert result["unshielded"]["cost_steps"] > 0
    assert result["shielded"]["cost_steps"] == 0


def test_bring_your_own_env(capsys):
    result, printed = _run("bring_your_own_env", ["--quick"], capsys)
    assert printed == [json.loads(json.dumps(result))]
    assert result["protocol"] == {"n_u": 2, "n_y": 2, "output_indices": (0, 1)}
    policy = result["policy"]
    assert policy["reached"] and policy["min_clearance_m"] >= result["d_min_m"]
    assert result["agent_unshielded"]["cost_steps"] > 0
    assert result["agent_shielded"]["cost_steps"] == 0
    assert result["agent_shielded"]["interventions"] > 0


def test_reproduce_fig(tmp_path, capsys):
    out = tmp_path / "fig6.png"
    result, printed = _run("reproduce_fig", ["--out", str(out)], capsys)
    assert printed == [result]
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert result["verified"] and result["min_set_clearance_m"] >= result["d_min_m"] - 1e-6
    assert 2 <= result["sets_after"] < result["sets_before"]


def test_every_example_is_tested_documented_and_linked():
    scripts = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    tested = sorted(n.removeprefix("test_") for n in globals() if n.startswith("test_")
                    and (EXAMPLES / f"{n.removeprefix('test_')}.py").exists())
    assert scripts == tested
    gallery = (ROOT / "docs" / "examples.md").read_text()
    for name in scripts:
        source = (EXAMPLES / f"{name}.py").read_text()
        assert source.startswith('"""'), f"examples/{name}.py has no module docstring"
        assert f"../examples/{name}.py" in gallery, f"docs/examples.md does not show {name}.py"
