"""Register the environments with Gymnasium (imported by ``import aoisearch``).

Each id has a single-environment entry point and a native vector one, so both
``gymnasium.make(id)`` and ``gymnasium.make_vec(id, num_envs=N,
vectorization_mode="vector_entry_point")`` work. Entry points are strings: registering imports
nothing heavy.
"""

from __future__ import annotations

import gymnasium

# (id, module, single-environment class, vector-environment class)
ENVIRONMENTS: tuple[tuple[str, str, str, str], ...] = (
    ("aoisearch/Navigate-v0", "aoisearch.envs.navigate", "NavigateEnv", "NavigateVectorEnv"),
    ("aoisearch/Exploit-v0", "aoisearch.envs.exploit", "ExploitEnv", "ExploitVectorEnv"),
    ("aoisearch/Mission-v0", "aoisearch.envs.mission", "MissionEnv", "MissionVectorEnv"),
)

ENV_IDS: tuple[str, ...] = tuple(row[0] for row in ENVIRONMENTS)


def register_all() -> None:
    """Register every id of :data:`ENVIRONMENTS` that is not registered yet."""
    for env_id, module, single, vector in ENVIRONMENTS:
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point=f"{module}:{single}",
            vector_entry_point=f"{module}:{vector}",
            disable_env_checker=False,
        )


register_all()
