"""docs/env_protocol.md: its snippets run as written, and the tutorial env is the tested one."""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOC = (ROOT / "docs" / "env_protocol.md").read_text()


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.+?)\n```", DOC, flags=re.S)


def test_doc_tutorial_env_is_tests_tutorial_env():
    env_code = _blocks("python")[0]
    assert "class PointRobotEnv(gym.Env)" in env_code
    assert env_code in (ROOT / "tests" / "envs" / "tutorial_env.py").read_text()


def test_doc_snippets_run_and_print_the_documented_error():
    ns: dict[str, object] = {"__name__": "env_protocol_doc"}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        for code in _blocks("python"):
            exec(compile(code, "docs/env_protocol.md", "exec"), ns)  # noqa: S102
    assert out.getvalue().strip() == _blocks("text")[0].strip()


def test_doc_table_names_every_adapter_keyword():
    import inspect

    from safe_deepc_gym.envs import env_interface

    keywords = [k for k in inspect.signature(env_interface).parameters if k != "env"]
    table = DOC.split("| what |", 1)[1].split("\n\n", 1)[0]
    for k in keywords:
        assert f"`{k}=`" in table, k
