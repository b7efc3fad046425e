"""The library logs (one logger per module under ``safe_deepc_gym``) and never prints."""

from __future__ import annotations

import ast
import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PKG = Path(__file__).resolve().parents[1] / "safe_deepc_gym"
#: modules allowed to print: the command line's own output
PRINTING = {"cli.py", "experiments/sweep_commands.py"}  # + the commands' "wrote ..." lines
#: printing that the sweep runner's progress bar replaces (the Monte Carlo's per-task lines)
PENDING: set[str] = set()


def test_package_logger_has_a_null_handler() -> None:
    import safe_deepc_gym  # noqa: F401

    handlers = logging.getLogger("safe_deepc_gym").handlers
    assert any(isinstance(h, logging.NullHandler) for h in handlers)


def test_library_records_are_silent_until_logging_is_configured() -> None:
    code = ("import logging, safe_deepc_gym; "
            "logging.getLogger('safe_deepc_gym.control.recovery').warning('a fallback')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600, check=False)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_no_print_in_the_library() -> None:
    found = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).as_posix()
        if rel in PRINTING | PENDING:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id == "print"):
                found.append(f"{rel}:{node.lineno}")
    assert found == [], f"print() in the library (log instead): {found}"


def test_tracker_failure_is_a_log_record_not_a_warning(caplog: pytest.LogCaptureFixture) -> None:
    import warnings
    from types import SimpleNamespace

    from safe_deepc_gym.control import DeePCTracker
    from safe_deepc_gym.data import IOData, excitation_signal
    from safe_deepc_gym.geometry import Polytope

    box = Polytope.from_bounds([-1.0, -1.0], [1.0, 1.0])
    u = excitation_signal(box, 120, seed=0)
    y = np.vstack([np.zeros((1, 2)), np.cumsum(0.1 * u, axis=0)[:-1]])
    plan = SimpleNamespace(sets=[Polytope.from_bounds([-0.5, -0.5], [0.5, 0.5])],
                           references=np.zeros((0, 2)))
    tr = DeePCTracker(IOData(u, y, 0.1), plan, T_ini=2, N=3, input_set=box, n_x=2)
    with warnings.catch_warnings(record=True) as rec, \
            caplog.at_level(logging.WARNING, logger="safe_deepc_gym"):
        warnings.simplefilter("always")
        tr.predict(None, output=np.array([np.nan, 0.0]))  # invalid output: the stop input
    assert tr.last_diagnostics.status == "invalid_output"
    assert [r.name for r in caplog.records] == ["safe_deepc_gym.control.recovery"]
    assert "invalid output" in caplog.records[0].getMessage()
    assert [str(w.message) for w in rec] == []
