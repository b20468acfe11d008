"""The batched world simulator: positions, camera, seen/visited, allocentric map, regions."""

from aoisearch.sim.config import SelectorConfig, WorldConfig
from aoisearch.sim.constants import NUM_ACTIONS, Action, EgoMode
from aoisearch.sim.handover import (
    HandoverConfig,
    LegTracker,
    Phase,
    exploit_gain,
    exploit_should_end,
)
from aoisearch.sim.layout import StateLayout
from aoisearch.sim.regions import Segmentation, segment
from aoisearch.sim.world import Observation, StepInfo, World

__all__ = [
    "NUM_ACTIONS",
    "Action",
    "EgoMode",
    "HandoverConfig",
    "LegTracker",
    "Observation",
    "Phase",
    "Segmentation",
    "SelectorConfig",
    "StateLayout",
    "StepInfo",
    "World",
    "WorldConfig",
    "exploit_gain",
    "exploit_should_end",
    "segment",
]
