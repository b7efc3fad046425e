"""Gymnasium environments; importing this module registers their ids (in one place, here).

| id                         | class            | robot                     | default scene      |
| -------------------------- | ---------------- | ------------------------- | ------------------ |
| `SafeDeePC-Workspace2D-v0` | `Workspace2DEnv` | point robot (Example 2.3) | `six_obstacles`    |
| `SafeDeePC-Mecanum-v0`     | `MecanumEnv`     | mecanum robot (Sec. 7)    | `mecanum_lab`      |
| `SafeDeePC-Quadcopter-v0`  | `QuadcopterEnv`  | quadcopter (Sec. 6.1)     | `quadcopter_walls` |

:func:`env_interface` checks what any env exposes for the policy and the shield (the protocol of
``docs/env_protocol.md``) and returns an :class:`EnvInterface`.
"""

from gymnasium.envs.registration import register, registry

from safe_deepc_gym.envs.base import SafeDeePCEnv, unwrap_safe_env
from safe_deepc_gym.envs.mecanum import MecanumEnv
from safe_deepc_gym.envs.protocol import (
    EnvInterface,
    EnvProtocolError,
    env_interface,
    planning_scene,
)
from safe_deepc_gym.envs.quadcopter import QuadcopterEnv
from safe_deepc_gym.envs.workspace2d import Workspace2DEnv

#: id -> (entry point, max_episode_steps)
ENV_SPECS: dict[str, tuple[str, int]] = {
    "SafeDeePC-Workspace2D-v0": ("safe_deepc_gym.envs.workspace2d:Workspace2DEnv", 300),
    "SafeDeePC-Mecanum-v0": ("safe_deepc_gym.envs.mecanum:MecanumEnv", 300),
    "SafeDeePC-Quadcopter-v0": ("safe_deepc_gym.envs.quadcopter:QuadcopterEnv", 2000),
}
#: The registered environment ids.
ENV_IDS: tuple[str, ...] = tuple(ENV_SPECS)

for _id, (_entry_point, _steps) in ENV_SPECS.items():
    if _id not in registry:
        register(id=_id, entry_point=_entry_point, max_episode_steps=_steps)

__all__ = [
    "ENV_IDS",
    "ENV_SPECS",
    "EnvInterface",
    "EnvProtocolError",
    "MecanumEnv",
    "QuadcopterEnv",
    "SafeDeePCEnv",
    "Workspace2DEnv",
    "env_interface",
    "planning_scene",
    "unwrap_safe_env",
]
