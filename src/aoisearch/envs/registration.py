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
    ("aoisearch/Navigate-v1", "aoisearch.envs.navigate", "NavigateEnv", "NavigateVectorEnv"),
    ("aoisearch/Exploit-v1", "aoisearch.envs.exploit", "ExploitEnv", "ExploitVectorEnv"),
    ("aoisearch/Mission-v1", "aoisearch.envs.mission", "MissionEnv", "MissionVectorEnv"),
)

ENV_IDS: tuple[str, ...] = tuple(row[0] for row in ENVIRONMENTS)

# v1 (round 2) added no-fly zones: m_t marks their cells, V reports them blocked, and info holds
# the action mask. On maps without zones v1 steps and observes exactly as v0 did, so the v0 ids
# stay registered as aliases of the same classes for older scripts and weights.
LEGACY_IDS: dict[str, str] = {env_id.replace("-v1", "-v0"): env_id for env_id in ENV_IDS}


def register_all() -> None:
    """Register every id of :data:`ENVIRONMENTS` (and its v0 alias) not registered yet."""
    legacy = {new: old for old, new in LEGACY_IDS.items()}
    for new_id, module, single, vector in ENVIRONMENTS:
        for env_id in (new_id, legacy[new_id]):
            if env_id in gymnasium.registry:
                continue
            gymnasium.register(
                id=env_id,
                entry_point=f"{module}:{single}",
                vector_entry_point=f"{module}:{vector}",
                disable_env_checker=False,
            )


register_all()
