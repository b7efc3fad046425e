"""The optimised hot path computes what the straightforward one did, bit for bit.

The record ``tests/control/data/hot_path_reference.npz`` was made by ``hot_path_cases.py`` on
the code before the tracker's and the shield's per-step bookkeeping was optimised: seeded
closed loops of the tracker (point robot: ROPT, OPT with the full record, a lookahead, a time
budget that stops solves; the mecanum's ``from_env`` tracker with a stall's rank cut)
and of the shield (noise-free and 5 mm, random, goal and adversarial agents). Every applied
input and every diagnostic value except the wall times must be the same bits. On another
platform (CPU, numpy/BLAS, solver versions) the rounding may differ: the test is skipped there.
"""

import numpy as np
import pytest
from hot_path_cases import REFERENCE, fingerprint, shield_runs, tracker_runs

_REF = np.load(REFERENCE, allow_pickle=False)
_SAME_PLATFORM = str(_REF["fingerprint"]) == fingerprint()
pytestmark = pytest.mark.skipif(
    not _SAME_PLATFORM,
    reason=f"record made on {_REF['fingerprint']}, this is {fingerprint()}: rerun "
           "tests/control/hot_path_cases.py on the code before a change to compare there")


def _bits(a: np.ndarray) -> np.ndarray:
    """The array's bytes (floats compared as bits: -0.0 != 0.0, NaN payloads kept)."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint8) if a.dtype.kind in "fiub" else a


def _compare(got: dict[str, np.ndarray], prefix: str) -> None:
    keys = sorted(k for k in _REF.files if k.startswith(prefix))
    assert keys and sorted(k for k in got if k.startswith(prefix)) == keys
    bad = []
    for k in keys:
        ref, new = _REF[k], got[k]
        if ref.shape != new.shape or ref.dtype != new.dtype or not np.array_equal(
                _bits(ref), _bits(new)):
            diff = (float(np.nanmax(np.abs(ref - new))) if ref.shape == new.shape
                    and ref.dtype.kind == "f" else "shape/dtype/values")
            bad.append(f"{k}: {diff}")
    assert not bad, "changed: " + "; ".join(bad)


def test_tracker_steps_are_bit_identical_to_the_record():
    _compare(tracker_runs(), "tracker/")


def test_shield_steps_are_bit_identical_to_the_record():
    _compare(shield_runs(), "shield/")
