"""The baselines import in any order, and the old control.baselines paths keep working."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NAMES = [
    "AffinePredictor", "ContractionQP", "IdentificationError", "MIPDeePC", "MIPPath",
    "MIPPathError", "ModelMPC", "ReferenceTrackingDeePC", "StateSpaceModel",
    "SubspaceSafeSetController", "TrackingQP", "n4sid", "plan_mip_path", "predictor_from_deepc",
    "predictor_from_state_space", "timed_reference",
]


@pytest.mark.parametrize("first", [
    "safe_deepc_gym.baselines",
    "safe_deepc_gym.control.baselines",
    "safe_deepc_gym.control.baselines.n4sid",
])
def test_fresh_interpreter_imports_in_any_order(first: str) -> None:
    code = (
        "import warnings\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        f"import {first}\n"
        "import safe_deepc_gym.baselines as new, safe_deepc_gym.control.baselines as old\n"
        f"names = {NAMES!r}\n"
        "assert sorted(new.__all__) == sorted(names)\n"
        "assert all(getattr(new, n) is getattr(old, n) for n in names if n != 'n4sid')\n"
        "assert callable(new.n4sid)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       env={"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr


def test_old_module_paths_reexport_the_moved_names_with_a_warning() -> None:
    from safe_deepc_gym.baselines import mip_deepc, mip_path, mpc, subspace
    from safe_deepc_gym.control.baselines import controllers
    from safe_deepc_gym.control.baselines import mip_path as old_mip_path

    with pytest.warns(DeprecationWarning, match="safe_deepc_gym.baselines.mip_deepc"):
        assert controllers.MIPDeePC is mip_deepc.MIPDeePC
    with pytest.warns(DeprecationWarning):
        assert controllers.ModelMPC is mpc.ModelMPC
    with pytest.warns(DeprecationWarning):
        assert controllers.SubspaceSafeSetController is subspace.SubspaceSafeSetController
    with pytest.warns(DeprecationWarning):
        assert old_mip_path.plan_mip_path is mip_path.plan_mip_path
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        _ = controllers.nothing
