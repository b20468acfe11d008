"""The batched world simulator: positions, camera, seen/visited, allocentric map, regions."""

from aoisearch.sim.config import SelectorConfig, WorldConfig
from aoisearch.sim.constants import NUM_ACTIONS, Action, EgoMode
from aoisearch.sim.regions import Segmentation, segment
from aoisearch.sim.world import Observation, StepInfo, World

__all__ = [
    "NUM_ACTIONS",
    "Action",
    "EgoMode",
    "Observation",
    "Segmentation",
    "SelectorConfig",
    "StepInfo",
    "World",
    "WorldConfig",
    "segment",
]
