"""Every ``python scripts/NAME.py --flag ...`` quoted in the README, docs/, examples/ and scripts/
names a script that exists and only flags that its parser defines.

A results table's command must still run as written; a renamed or removed flag (or script)
leaves the docs quoting a command that fails. The flags a script knows are the ``"--name"``
literals of its source and of the module it takes its parser from
(:mod:`safe_deepc_gym.experiments.sweep_commands`, or the script it runs), read statically: no
script is imported or run.
"""

from __future__ import annotations

import re
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: ``python scripts/x.py`` and its arguments, up to the end of the line, a backtick or a table cell
#: (a backslash-newline continues the command).
_COMMAND = re.compile(r"python (scripts/[A-Za-z0-9_]+\.py)((?:[ \t]+(?:\\\n\s*)?[^\s`|)]+)*)")
_FLAG_LITERAL = re.compile(r"""["'](--[a-z][a-z0-9-]*)["']""")
_SWEEP = ROOT / "safe_deepc_gym" / "experiments" / "sweep_commands.py"


def _quoting_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md")),
            *sorted((ROOT / "examples").glob("*.py")), *sorted((ROOT / "scripts").glob("*.py"))]


@cache
def _known_flags(script: str) -> frozenset[str]:
    src = (ROOT / script).read_text(encoding="utf-8")
    flags = set(_FLAG_LITERAL.findall(src)) | {"--help"}
    if "sweep_commands" in src:
        flags |= set(_FLAG_LITERAL.findall(_SWEEP.read_text(encoding="utf-8")))
    for other in re.findall(r'with_name\("([A-Za-z0-9_]+\.py)"\)', src):  # a script run by name
        flags |= _known_flags(f"scripts/{other}")
    return frozenset(flags)


def quoted_commands(text: str) -> list[tuple[str, list[str]]]:
    """``(script, flags)`` of every ``python scripts/...`` command in ``text``."""
    out = []
    for m in _COMMAND.finditer(text):
        toks = m.group(2).replace("\\\n", " ").split()
        flags = [t.strip("[]").split("=")[0].rstrip(".,;:") for t in toks]
        out.append((m.group(1), [f for f in flags if f.startswith("--")]))
    return out


def test_the_docs_quote_many_commands() -> None:
    n = sum(len(quoted_commands(f.read_text(encoding="utf-8"))) for f in _quoting_files())
    assert n >= 50, f"only {n} quoted commands found: is the pattern still right?"


@pytest.mark.parametrize("path", _quoting_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_quoted_commands_name_existing_scripts_and_flags(path: Path) -> None:
    bad = []
    for script, flags in quoted_commands(path.read_text(encoding="utf-8")):
        if not (ROOT / script).is_file():
            bad.append(f"{script}: no such script")
            continue
        bad += [f"{script} {f}: no such flag" for f in flags if f not in _known_flags(script)]
    assert not bad, f"{path.relative_to(ROOT)} quotes commands that cannot run: {bad}"


def test_an_unknown_flag_is_found() -> None:
    (script, flags), = quoted_commands("`python scripts/bench_planning.py --shapes --quick`")
    assert script == "scripts/bench_planning.py" and flags == ["--shapes", "--quick"]
    assert "--shapes" not in _known_flags(script) and "--quick" in _known_flags(script)
