from __future__ import annotations

import gymnasium as gym
import pytest

import safe_deepc_gym.envs  # noqa: F401  (registers the ids)

#: (id, make kwargs) for every registered env and variant
VARIANTS = [
    ("SafeDeePC-Workspace2D-v0", {}),
    ("SafeDeePC-Mecanum-v0", {}),
    ("SafeDeePC-Quadcopter-v0", {"dynamics": "linear"}),
    ("SafeDeePC-Quadcopter-v0", {"dynamics": "nonlinear"}),
    # the paper's units: rotor thrusts in N (the default is [-1, 1]^4)
    ("SafeDeePC-Quadcopter-v0", {"dynamics": "linear", "normalize_actions": False}),
]
VARIANT_IDS = ["workspace2d", "mecanum", "quad-linear", "quad-nonlinear", "quad-thrust-n"]


@pytest.fixture(params=VARIANTS, ids=VARIANT_IDS)
def variant(request):
    return request.param


@pytest.fixture
def make(variant):
    env_id, kwargs = variant
    envs = []

    def _make(**extra):
        env = gym.make(env_id, **{**kwargs, **extra})
        env.action_space.seed(0)  # every env.action_space.sample() of a test is a seeded draw
        envs.append(env)
        return env

    yield _make
    for e in envs:
        e.close()
