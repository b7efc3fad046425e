"""The command line's conventions: ``--version``, ``python -m safe_deepc_gym``, the top-level
help, and ``-v``/``-q`` configuring the package's logging."""

from __future__ import annotations

import logging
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
                       text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    assert "mecanum_lab" in r.stdout


def test_top_level_help_describes_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "Command-line entry point" not in out  # not the module's raw docstring
    assert "data-enabled predictive control (DeePC)" in out
    for line in ("demo         collect data, plan safe sets", "scenes       list the paper's",
                 "-v, --verbose", "-q, --quiet", "examples:", "safe-deepc demo --env quadcopter"):
        assert line in out, line


def test_python_dash_m_help() -> None:
    r = subprocess.run([sys.executable, "-m", "safe_deepc_gym", "--help"], capture_output=True,
                       text=True, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    assert "commands:" in r.stdout and "examples:" in r.stdout and r.stderr == ""


@pytest.mark.parametrize(("argv", "shown"), [
    ([], {"WARNING"}),
    (["-v"], {"WARNING", "INFO"}),
    (["-vv"], {"WARNING", "INFO", "DEBUG"}),
    (["-q"], set()),
])
def test_verbosity_sets_what_is_logged(argv: list[str], shown: set[str],
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from safe_deepc_gym.cli import _parser, configure_logging

    args = _parser().parse_args(["scenes", *argv])
    configure_logging(-1 if args.quiet else args.verbose)
    log = logging.getLogger("safe_deepc_gym.control.recovery")
    log.debug("a debug record")
    log.info("an info record")
    log.warning("DeePCTracker: a fallback")
    err = capsys.readouterr().err
    assert ("WARNING safe_deepc_gym.control.recovery: DeePCTracker: a fallback" in err) == (
        "WARNING" in shown)
    assert ("an info record" in err) == ("INFO" in shown)
    assert ("a debug record" in err) == ("DEBUG" in shown)
    configure_logging(0)  # a second call replaces the handler: one line per record
    log.warning("once")
    assert capsys.readouterr().err.count("once") == 1


def test_scenes_prints_no_log_noise(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["-q", "scenes"]) == 0
    out, err = capsys.readouterr()
    assert "six_obstacles" in out and err == ""
