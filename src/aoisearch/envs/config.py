"""Typed, validated configuration of the three environments (one frozen dataclass per concern)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from aoisearch.config import check_choice, check_int, check_range
from aoisearch.envs.rewards import REWARD_SOURCES, ExploitRewardConfig, NavigateRewardConfig
from aoisearch.errors import ConfigError
from aoisearch.sim import HandoverConfig, SelectorConfig, WorldConfig

START_MODES = ("default", "aoi")


def _check_type(owner: str, name: str, value: Any, cls: type) -> None:
    if not isinstance(value, cls):
        raise ConfigError(
            f"{owner}.{name} must be a {cls.__name__}, got {value!r} ({type(value).__name__})"
        )


@dataclass(frozen=True, kw_only=True)
class MapSourceConfig:
    """Where an environment takes its maps from when no map arrays are passed to it."""

    source: str = "paper"
    """A scenario preset name (``aoisearch.scenario``) or a directory of ``.npz`` maps."""
    count: int | None = 35
    """Maps to take; the paper trains on 35. None: every map of a folder, or the preset's own
    default count."""
    seed: int = 1
    """Seed of a generated map set. The evaluation's default is 0 (the test maps), so the
    environments train on other maps by default."""

    def __post_init__(self) -> None:
        owner = "MapSourceConfig"
        if not isinstance(self.source, str) or not self.source:
            raise ConfigError(
                f"{owner}.source must be a preset name or a directory, got {self.source!r}"
            )
        if self.count is not None:
            check_int(owner, "count", self.count, 1, 1_000_000)
        check_int(owner, "seed", self.seed, 0)


@dataclass(frozen=True, kw_only=True)
class AblationConfig:
    """The paper's ablation switches (Table II); all off by default."""

    no_visits: bool = False
    """Zero the V values of the 4 neighbours in the state ("no V")."""
    binary_visits: bool = False
    """V is 1 for a visited cell, 0 otherwise, instead of n / (n + 1) ("binary V")."""
    no_ego_map: bool = False
    """Zero the egocentric map m_t ("no m")."""

    def __post_init__(self) -> None:
        for name in ("no_visits", "binary_visits", "no_ego_map"):
            _check_type("AblationConfig", name, getattr(self, name), bool)


@dataclass(frozen=True, kw_only=True)
class _TaskConfig:
    """Fields every environment shares."""

    world: WorldConfig = field(default_factory=WorldConfig)
    """The batched world: camera half-size, budget, region grid, AoI threshold, visit encoding."""
    maps: MapSourceConfig = field(default_factory=MapSourceConfig)
    """Where the maps come from when none are passed to the environment."""
    ablation: AblationConfig = field(default_factory=AblationConfig)
    """The paper's ablation switches."""

    def __post_init__(self) -> None:
        owner = type(self).__name__
        _check_type(owner, "world", self.world, WorldConfig)
        _check_type(owner, "maps", self.maps, MapSourceConfig)
        _check_type(owner, "ablation", self.ablation, AblationConfig)

    @property
    def resolved_world(self) -> WorldConfig:
        """The world's config with the ablations applied (binary V sets the visit encoding)."""
        if self.ablation.binary_visits and self.world.visit_encoding != "binary":
            return dataclasses.replace(self.world, visit_encoding="binary")
        return self.world


@dataclass(frozen=True, kw_only=True)
class StartConfig:
    """How a sub-task episode begins: a new mission, or the next leg of the current one."""

    carry_knowledge: bool = True
    """Keep a mission's world between episodes until its budget is spent (realistic states)."""
    warmup_max_steps: int = 0
    """A new mission first flies a random walk of 0..warmup_max_steps steps (uniform)."""
    warmup_persistence: float = 0.9
    """Probability that a warm-up step repeats the previous move (long straight legs)."""
    start_mode: str = "default"
    """Start cell of a new mission: 'default' (the world's seeded draw) or 'aoi' (an AoI cell)."""

    def __post_init__(self) -> None:
        owner = "StartConfig"
        _check_type(owner, "carry_knowledge", self.carry_knowledge, bool)
        check_int(owner, "warmup_max_steps", self.warmup_max_steps, 0, 10_000_000)
        check_range(owner, "warmup_persistence", self.warmup_persistence, 0.0, 1.0)
        check_choice(owner, "start_mode", self.start_mode, START_MODES)


def _check_leg(config: NavigateEnvConfig | ExploitEnvConfig) -> None:
    owner = type(config).__name__
    _check_type(owner, "selector", config.selector, SelectorConfig)
    _check_type(owner, "handover", config.handover, HandoverConfig)
    _check_type(owner, "start", config.start, StartConfig)
    check_choice(owner, "reward_source", config.reward_source, REWARD_SOURCES)
    if config.start.warmup_max_steps >= config.world.budget_steps:
        raise ConfigError(
            f"{owner}.start.warmup_max_steps = {config.start.warmup_max_steps} leaves no budget "
            f"for the episode (WorldConfig.budget_steps = {config.world.budget_steps}); "
            "use fewer warm-up steps"
        )


@dataclass(frozen=True, kw_only=True)
class NavigateEnvConfig(_TaskConfig):
    """Configuration of ``aoisearch/Navigate-v1`` (target-directed navigation, pi_n)."""

    selector: SelectorConfig = field(default_factory=SelectorConfig)
    """Weights of the region selector (paper Eq. 5) that picks each episode's target."""
    handover: HandoverConfig = field(default_factory=HandoverConfig)
    """kappa_1 (``navigate_max_steps``) ends an episode that has not reached its region."""
    reward: NavigateRewardConfig = field(default_factory=NavigateRewardConfig)
    """R_n's constants."""
    reward_source: str = "detector"
    """Rewards from what the drone sees ('detector') or from the ground truth ('truth')."""
    start: StartConfig = field(default_factory=StartConfig)
    """New missions and carry-over between episodes."""
    exclude_current_region: bool = True
    """Never pick the region the drone is in as the target (navigating there is empty)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_leg(self)
        _check_type("NavigateEnvConfig", "reward", self.reward, NavigateRewardConfig)
        _check_type(
            "NavigateEnvConfig", "exclude_current_region", self.exclude_current_region, bool
        )
        if self.exclude_current_region and self.world.num_regions < 2:
            raise ConfigError(
                "NavigateEnvConfig.exclude_current_region needs at least 2 regions; got a "
                f"{self.world.region_rows} x {self.world.region_cols} grid. Use more regions "
                "(WorldConfig.region_rows / region_cols) or set exclude_current_region=False"
            )


@dataclass(frozen=True, kw_only=True)
class ExploitEnvConfig(_TaskConfig):
    """Configuration of ``aoisearch/Exploit-v1`` (AoI exploitation, pi_r)."""

    selector: SelectorConfig = field(default_factory=SelectorConfig)
    """Weights of the region selector, re-evaluated every kappa_2 steps."""
    handover: HandoverConfig = field(default_factory=HandoverConfig)
    """kappa_2 (``check_every``), ``min_gain`` and ``exploit_max_steps``."""
    reward: ExploitRewardConfig = field(default_factory=ExploitRewardConfig)
    """R_e's constants."""
    reward_source: str = "detector"
    """Rewards from what the drone sees ('detector') or from the ground truth ('truth')."""
    start: StartConfig = field(
        default_factory=lambda: StartConfig(carry_knowledge=False, start_mode="aoi")
    )
    """By default every episode is a new mission started on a random AoI cell: the kappa_2
    rule ends an episode when the selector prefers another region, so the next episode should
    not exploit the same one."""

    def __post_init__(self) -> None:
        super().__post_init__()
        _check_leg(self)
        _check_type("ExploitEnvConfig", "reward", self.reward, ExploitRewardConfig)


@dataclass(frozen=True, kw_only=True)
class MissionEnvConfig(_TaskConfig):
    """Configuration of ``aoisearch/Mission-v1`` (the whole search with its budget)."""

    global_block: int = 10
    """Side, in cells, of one block of the coarse global view (18 x 18 blocks on 180 x 180)."""
    reward_scale: float = 1.0
    """Multiplies the reward, the AoI coverage gained per step (which sums to at most 1)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("MissionEnvConfig", "global_block", self.global_block, 1, 4096)
        check_range("MissionEnvConfig", "reward_scale", self.reward_scale, 0.0, low_open=True)
