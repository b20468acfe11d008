"""The paper's random baseline: the selector / navigate / exploit framework with random actions.

Paper §V: it "uses the same proposed tasks of Target-Directed exploration and AoI exploitation,
but instead of using the DRL policies, randomly picks an action at each time step". Both slots of
the :class:`~aoisearch.policies.framework.RegionController` draw a uniform action among the five.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from aoisearch.config import check_int
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.framework import RegionController, SubPolicyFn
from aoisearch.policies.moves import mission_random_ints
from aoisearch.sim import NUM_ACTIONS, HandoverConfig, SelectorConfig, World
from aoisearch.types import BoolArray, IntArray

_NAVIGATE_STREAM = 1
_EXPLOIT_STREAM = 2


@dataclass(frozen=True, kw_only=True)
class RandomConfig:
    """Options of the random-in-framework baseline."""

    handover: HandoverConfig = field(default_factory=HandoverConfig)
    """kappa_1, kappa_2 and the exploitation limits of the framework."""
    selector: SelectorConfig = field(default_factory=SelectorConfig)
    """Weights of the region selector."""
    seed: int = 0
    """Mixed with each mission's seed; changes the random actions, not the start cells."""

    def __post_init__(self) -> None:
        check_int("RandomConfig", "seed", self.seed, 0)


_DRONE_MIX = 0x5BD1E995  # separates the random actions of the drones of one mission


def uniform_actions(stream: int, seed: int = 0) -> SubPolicyFn:
    """A sub-policy drawing a uniform action per mission and step from the mission's seed."""

    def act(world: World, missions: BoolArray) -> IntArray:
        del missions  # drawing for all is as cheap as drawing for some
        seeds = world.seeds + seed
        drone = getattr(world, "drone_index", None)  # a fleet's drones share the mission's seed
        if drone is not None and drone.any():
            seeds = seeds ^ (drone * _DRONE_MIX)  # drone 0 draws as the single drone would
        return mission_random_ints(seeds, world.steps, stream, NUM_ACTIONS)

    return act


def make_random(**options: object) -> Policy:
    """The random baseline; options: :class:`RandomConfig` fields."""
    config = from_options(RandomConfig, options)
    return RegionController(
        uniform_actions(_NAVIGATE_STREAM, config.seed),
        uniform_actions(_EXPLOIT_STREAM, config.seed),
        handover=config.handover,
        selector=config.selector,
        name="random",
    )
