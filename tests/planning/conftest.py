"""Shared fixtures of the planning tests."""

from __future__ import annotations

import pytest

from safe_deepc_gym.planning import SafeSetPlan, plan_safe_sets
from safe_deepc_gym.scenes import SCENE_NAMES


@pytest.fixture(scope="session")
def named_plans() -> dict[str, SafeSetPlan]:
    return {name: plan_safe_sets(name) for name in SCENE_NAMES}
