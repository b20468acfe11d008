"""The harness with K drones per mission: mission curves, overlap, drone-steps, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.experiments import EvalConfig, evaluate
from aoisearch.policies import make_policy
from aoisearch.sim import WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.testing import random_map


@pytest.fixture(scope="module")
def maps():
    return [random_map(34, 34, seed) for seed in (31, 32)]


def _config(**overrides) -> EvalConfig:
    base = {
        "methods": ("lawnmower", "greedy"),
        "num_seeds": 2,
        "budget_steps": 900,
        "batch_size": 3,
        "num_workers": 1,
        "world": WorldConfig(start_low=2, start_high=31),
    }
    return EvalConfig(**(base | overrides))


def test_k_drones_report_mission_curves_overlap_and_drone_steps(maps, tmp_path) -> None:
    one = evaluate(_config(), maps, progress=False)
    three = evaluate(_config(drones=3), maps, progress=False, out=tmp_path)
    for name in ("lawnmower", "greedy"):
        solo, fleet = one.summary["methods"][name], three.summary["methods"][name]
        assert "drones" not in solo and fleet["drones"] == 3
        assert fleet["steps_to_aoi"]["90"]["mean"] < 0.6 * solo["steps_to_aoi"]["90"]["mean"]
        for level, entry in fleet["steps_to_aoi"].items():
            assert fleet["drone_steps_to_aoi"][level]["mean"] == 3 * entry["mean"]
        assert 0.0 <= fleet["overlap_at_90"]["mean"] <= fleet["overlap"]["mean"] < 1.0
    # the mission curve is what a FleetWorld flying the same missions records
    world = FleetWorld(maps, 4, _config().world_config, drones=3)
    world.reset(three.mission_seeds, three.map_index)
    policy = make_policy("lawnmower")
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    np.testing.assert_array_equal(
        three.curves["lawnmower"]["aoi_coverage"], world.hist_aoi[world.lead]
    )
    overlap = world.overlap_fraction
    assert three.summary["methods"]["lawnmower"]["overlap"]["mean"] == pytest.approx(overlap.mean())
    # a resumed run reads the kept units, fleet measures included
    again = evaluate(_config(drones=3), maps, progress=False, out=tmp_path, resume=True)

    def numbers(summary: dict) -> dict:
        return {
            name: {k: v for k, v in info.items() if k != "unit_time_s"}
            for name, info in summary["methods"].items()
        }

    assert numbers(again.summary) == numbers(three.summary)


@pytest.mark.parametrize("drones", [0, -2, 2.5])
def test_a_bad_number_of_drones_is_refused(drones: object) -> None:
    with pytest.raises(ConfigError, match="drones per mission must be an integer"):
        _config(drones=drones)


def test_fleet_measures_under_return_to_home_are_the_landed_missions(maps) -> None:
    """Missions that land before the budget keep their overlap and AoI to the end of it."""
    world_config = WorldConfig(start_low=2, start_high=31, return_home=True, reserve_steps=5)
    config = _config(methods=("greedy",), budget_steps=300, world=world_config, drones=3)
    result = evaluate(config, maps, progress=False)
    world = FleetWorld(maps, 4, config.world_config, drones=3)
    world.reset(result.mission_seeds, result.map_index)
    policy = make_policy("greedy")
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    assert world.landed.all() and world.steps.max() < 300
    summary = result.summary["methods"]["greedy"]
    assert summary["overlap"]["mean"] == pytest.approx(world.overlap_fraction.mean())
    assert 0.0 < summary["overlap_at_90"]["mean"] <= summary["overlap"]["mean"]
    curves = result.curves["greedy"]["aoi_coverage"]
    np.testing.assert_array_equal(curves[:, -1], world.mission_coverage.astype(np.float32))
    np.testing.assert_array_equal(curves, world.hist_aoi[world.curve_rows])
