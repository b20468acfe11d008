"""LiveMission: fed the simulator's own frames, it flies exactly the simulator's path."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError, FieldError
from aoisearch.field import CameraDetector, GeoReference, ImageryScene, LiveMission
from aoisearch.policies import make_policy
from aoisearch.sim import World, WorldConfig


def simulator_run(scene: ImageryScene, method: str, config: WorldConfig, start) -> World:
    """The reference: the batched world with B = 1 over the scene's map, stepped to the end."""
    world = World([scene.aoi_map()], 1, config)
    policy = make_policy(method)
    world.reset([0], starts=[start])
    policy.reset(world)
    path = [tuple(world.pos[0])]
    while not world.done[0]:
        world.step(policy.act(world))
        path.append(tuple(world.pos[0]))
    world.path = np.array(path)  # type: ignore[attr-defined]
    return world


def fly_live(scene: ImageryScene, geo: GeoReference, method: str, config, start) -> LiveMission:
    """Drive LiveMission through lat/lon only, with the camera frame under each position."""
    live = LiveMission(scene.shape, geo, method, config, detector=scene.detector)
    position = geo.centre_latlon(*start)
    waypoint = live.start(*position, scene.frame_at(*geo.cell_of(*position)))
    while waypoint is not None:
        waypoint = live.update(*waypoint, scene.frame_at(*geo.cell_of(*waypoint)))
    return live


@pytest.mark.parametrize("method", ["lawnmower", "greedy"])
@pytest.mark.parametrize("scene_name", ["photo_scene", "synthetic_scene"])
def test_live_mission_equals_the_simulator(scene_name, method, geo, request) -> None:
    scene: ImageryScene = request.getfixturevalue(scene_name)
    config = WorldConfig(budget_steps=90)
    start = (3, 4)
    reference = simulator_run(scene, method, config, start)
    live = fly_live(scene, geo, method, config, start)
    assert live.done and live.target_cell is None
    np.testing.assert_array_equal(live.path, reference.path)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(live.known, reference.known[0])
    np.testing.assert_array_equal(live.world.visits, reference.visits)
    assert len(np.unique(live.path, axis=0)) > 20  # it really flew somewhere


def test_protocol_errors(synthetic_scene: ImageryScene, geo) -> None:
    config = WorldConfig(budget_steps=3)
    live = LiveMission(synthetic_scene.shape, geo, "lawnmower", config)
    frame = synthetic_scene.frame_at(5, 5)
    with pytest.raises(FieldError, match="start"):
        live.update(*geo.centre_latlon(5, 5), frame)
    with pytest.raises(FieldError, match="outside the area"):
        live.start(*geo.centre_latlon(1, 5), frame)
    waypoint = live.start(*geo.centre_latlon(5, 5), frame)
    assert waypoint is not None and live.target_cell != (5, 5)
    wrong = (5, 5) if live.target_cell != (5, 5) else (6, 6)
    with pytest.raises(FieldError, match="wait until the vehicle has reached"):
        live.update(*geo.centre_latlon(*wrong), frame)
    with pytest.raises(FieldError, match=r"\(5, 5\)"):
        live.advance(live.target_cell, np.zeros((3, 3)))
    while waypoint is not None:
        waypoint = live.advance(live.target_cell, np.zeros((5, 5)))
    assert live.done and len(live.path) == 4
    with pytest.raises(FieldError, match="done"):
        live.advance((5, 5), np.zeros((5, 5)))


def test_configuration_is_checked(synthetic_scene: ImageryScene, geo) -> None:
    with pytest.raises(ConfigError, match="footprint"):
        LiveMission((20, 24), geo, "lawnmower", detector=CameraDetector.blue_tarp(3))
    with pytest.raises(ConfigError, match="ground truth"):
        LiveMission((20, 24), geo, "oracle")
    with pytest.raises(ConfigError, match="unknown method"):
        LiveMission((20, 24), geo, "no_such_policy")
