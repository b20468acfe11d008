"""LiveMission: fed the simulator's own frames, it flies exactly the simulator's path."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aoisearch.errors import ConfigError, FieldError, MapFormatError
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


def _zoned_scene(scene: ImageryScene) -> tuple[ImageryScene, np.ndarray]:
    nofly = np.zeros(scene.shape, dtype=bool)
    nofly[2:12, 8:11] = True  # a wall from near the top, right of the start
    nofly[13:17, 14:20] = True
    return scene, nofly


@pytest.mark.parametrize("method", ["lawnmower", "greedy"])
def test_live_mission_flies_round_the_fields_zones_as_the_simulator(
    synthetic_scene, geo, method
) -> None:
    scene, nofly = _zoned_scene(synthetic_scene)
    config = WorldConfig(budget_steps=120)
    start = (3, 4)
    zoned_map = dataclasses.replace(scene.aoi_map(), nofly=nofly)
    world = World([zoned_map], 1, config)
    policy = make_policy(method)
    world.reset([0], starts=[start])
    policy.reset(world)
    path = [tuple(world.pos[0])]
    while not world.done[0]:
        world.step(policy.act(world))
        path.append(tuple(world.pos[0]))
    live = LiveMission(scene.shape, geo, method, config, detector=scene.detector, nofly=nofly)
    waypoint = live.start(*geo.centre_latlon(*start), scene.frame_at(*start))
    while waypoint is not None:
        waypoint = live.update(*waypoint, scene.frame_at(*geo.cell_of(*waypoint)))
    np.testing.assert_array_equal(live.path, path)
    assert not nofly[live.path[:, 0], live.path[:, 1]].any()
    assert live.path[:, 1].max() > 10  # it got past the wall


class _IntoTheZone:
    """A policy that always takes one action (here: towards a zone)."""

    def __init__(self, action: int) -> None:
        self.action = action

    def reset(self, world: World) -> None:
        pass

    def act(self, world: World) -> np.ndarray:
        return np.array([self.action])


def test_zone_targets_and_starts_are_refused_naming_the_zone(synthetic_scene, geo) -> None:
    from aoisearch.sim.constants import ACTION_DELTAS

    scene, nofly = _zoned_scene(synthetic_scene)
    right = int(np.flatnonzero((ACTION_DELTAS == (0, 1)).all(axis=1))[0])
    live = LiveMission(scene.shape, geo, _IntoTheZone(right), nofly=nofly)
    with pytest.raises(FieldError, match=r"cell \(5, 9\) in no-fly zone 1 of 2 \(rows 2..11"):
        live.start(*geo.centre_latlon(5, 9), scene.frame_at(5, 9))
    with pytest.raises(FieldError, match=r"refusing the waypoint at cell \(14, 15\).*zone 2 of 2"):
        live.check_target((14, 15))
    assert live.check_target((5, 6)) == (5, 6)
    # a policy pushing into the wall: the move is a hover, the waypoint never inside the zone
    waypoint = live.start(*geo.centre_latlon(5, 6), scene.frame_at(5, 6))
    assert live.target_cell == (5, 7)
    waypoint = live.update(*waypoint, scene.frame_at(5, 7))
    assert live.target_cell == (5, 7) and waypoint == geo.centre_latlon(5, 7)
    with pytest.raises(MapFormatError, match="shape"):
        LiveMission((20, 24), geo, "lawnmower", nofly=np.zeros((20, 23), dtype=bool))


def test_live_mission_flies_home_on_low_budget_by_the_simulators_rule(synthetic_scene, geo) -> None:
    from aoisearch.sim.battery import must_return

    scene, nofly = _zoned_scene(synthetic_scene)
    config = WorldConfig(budget_steps=60, return_home=True, reserve_steps=4)
    start = (3, 4)
    zoned_map = dataclasses.replace(scene.aoi_map(), nofly=nofly)
    world = World([zoned_map], 1, config)
    policy = make_policy("greedy")
    world.reset([0], starts=[start])
    policy.reset(world)
    path = [tuple(world.pos[0])]
    while not world.done[0]:
        world.step(policy.act(world))
        path.append(tuple(world.pos[0]))
    assert world.landed[0] and path[-1] == start
    live = LiveMission(scene.shape, geo, "greedy", config, detector=scene.detector, nofly=nofly)
    waypoint = live.start(*geo.centre_latlon(*start), scene.frame_at(*start))
    turned = None
    while waypoint is not None:
        if live.returning and turned is None:
            turned = len(live.path) - 1  # steps taken when the rule first sent it home
            remaining = config.budget_steps - turned
            steps_home = int(live.world.steps_home()[0])
            assert must_return(remaining, steps_home, config.reserve_steps)
        waypoint = live.update(*waypoint, scene.frame_at(*geo.cell_of(*waypoint)))
    np.testing.assert_array_equal(live.path, path)  # the same turn, the same way home
    assert live.landed and live.done and tuple(live.path[-1]) == live.home == start
    assert turned is not None and len(live.path) - 1 <= config.budget_steps - config.reserve_steps
    assert not nofly[live.path[:, 0], live.path[:, 1]].any()
