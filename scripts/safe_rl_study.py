"""The former name of ``scripts/compare_ppo.py`` (the safe-RL study): the same flags."""
import runpy
from pathlib import Path

runpy.run_path(str(Path(__file__).with_name("compare_ppo.py")), run_name="__main__")
