"""The README's Python snippets run as written, in order, in one namespace, and do what they say.

The PPO snippet trains for 20,000 steps (minutes): it is marked ``expensive`` (CI runs it in its
own step, ``python -m pytest -m expensive``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```python\n(.+?)\n```", text, re.S)


def _find(part: str) -> str:
    found = [b for b in _blocks() if part in b]
    assert len(found) == 1, f"expected one README snippet containing {part!r}, got {len(found)}"
    return found[0]


def test_the_readme_has_the_snippets_these_tests_run() -> None:
    assert len(_blocks()) == 4, "a README snippet was added or removed: run it in this file"


def test_env_track_save_load_snippets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the save snippet writes mecanum_policy.npz here
    ns: dict[str, Any] = {}
    exec(compile(_find('gym.make("SafeDeePC-Mecanum-v0")'), "README-env", "exec"), ns)
    info = ns["info"]
    for key in ("output", "clearance", "cost", "is_success", "applied_action"):
        assert key in info
    exec(compile(_find("DeePCTracker.from_env(env, seed=0)"), "README-track", "exec"), ns)
    info = ns["info"]
    assert info["is_success"] and info["cost"] == 0.0, info  # reached, never closer than d_min
    keys = {"T", "lambda_g", "lambda_sigma", "rank", "output_margin_m"}
    assert keys <= set(ns["policy"].autoconf)
    first = ns["policy"]
    exec(compile(_find("policy.save("), "README-save", "exec"), ns)
    assert (tmp_path / "mecanum_policy.npz").exists() and ns["policy"] is not first
    # the loaded policy acts like the saved one
    env = ns["env"]
    for pol in (first, ns["policy"]):
        obs, info = env.reset(seed=1)
        pol.reset()
        acts = []
        for _ in range(5):
            a, _ = pol.predict(obs, output=info["output"])
            obs, _, _, _, info = env.step(a)
            pol.observe(info["applied_action"], info["output"])
            acts.append(a.tolist())
        if pol is first:
            ref = acts
    assert acts == ref


@pytest.mark.expensive
def test_ppo_under_the_shield_snippet() -> None:
    ns: dict[str, Any] = {"gym": __import__("gymnasium")}
    import safe_deepc_gym  # noqa: F401

    exec(compile(_find("from stable_baselines3 import PPO"), "README-ppo", "exec"), ns)
    rec = ns["info"]["safety_filter"]
    for key in ("proposed", "applied", "intervened", "status", "fallback"):
        assert key in rec
