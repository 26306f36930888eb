"""The Gymnasium ids of hexdrake's environments, registered when this module is imported.

    import gymnasium
    env = gymnasium.make("hexdrake.rl.registration:HexapodLSA-v0", terrain="rocks", terrain_seed=3)

(`module:id` makes Gymnasium import this module first; `register_environments()` does the same
for code that has imported hexdrake.rl already.) Keyword arguments are HexapodEnv's
(hexdrake.rl.environment): terrain, terrain_seed, physics, seconds, reward, reward_scale,
render_mode. Episodes are truncated by the environment itself, at `seconds`.
"""

from __future__ import annotations

import gymnasium

#: id -> the action space it fixes (hexdrake.rl.actions).
ENVIRONMENT_IDS: dict[str, str] = {"HexapodLUA-v0": "lua", "HexapodLSA-v0": "lsa"}


def register_environments() -> None:
    """Registers every id of ENVIRONMENT_IDS (again: a no-op for ids already there)."""
    for env_id, action in ENVIRONMENT_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="hexdrake.rl.environment:HexapodEnv",
                kwargs={"action": action},
                disable_env_checker=True,
            )


register_environments()
