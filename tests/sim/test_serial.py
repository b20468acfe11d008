"""Small batches run the kernels' serial twins: the same missions, bit for bit, and no thread
count ever changes."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from aoisearch.sim import EgoMode, World, WorldConfig
from aoisearch.sim import world as world_module
from aoisearch.sim.fleet import FleetWorld
from aoisearch.sim.kernels import SERIAL
from aoisearch.testing import random_map

STATE = ("pos", "steps", "done", "seen", "visits", "known", "region_flown", "region_imaged",
         "region_aoi_seen", "aoi_mass", "ego_center", "local_target", "hist_aoi")  # fmt: skip


def rollout(batch: int, seed: int) -> tuple[World, list[np.ndarray]]:
    maps = [random_map(30, 34, seed=i) for i in range(3)]
    world = World(maps, batch, WorldConfig(budget_steps=60))
    rng = np.random.default_rng(seed)
    world.reset(np.arange(batch) + seed)
    world.set_targets(rng.integers(0, 9, batch), EgoMode.NAVIGATE)
    observed = []
    for t in range(70):
        world.step(rng.integers(0, 5, batch))
        if t == 30:
            half = np.arange(0, batch, 2)
            world.set_targets(rng.integers(0, 9, half.size), EgoMode.EXPLOIT, missions=half)
            world.reset(half + 100, missions=half)
        obs = world.observe()
        observed += [obs.state.copy(), obs.ego.copy()]
    return world, observed


@pytest.mark.parametrize("seed", [0, 1])
def test_serial_twins_equal_the_parallel_kernels(seed: int, monkeypatch) -> None:
    serial, serial_obs = rollout(5, seed)
    monkeypatch.setattr(world_module, "PARALLEL_MIN_MISSIONS", 0)  # the parallel kernels
    parallel, parallel_obs = rollout(5, seed)
    for name in STATE:
        np.testing.assert_array_equal(getattr(serial, name), getattr(parallel, name), err_msg=name)
    for a, b in zip(serial_obs, parallel_obs, strict=True):
        np.testing.assert_array_equal(a, b)


def test_every_parallel_kernel_has_a_serial_twin() -> None:
    for kernel, twin in SERIAL.items():
        assert kernel.targetoptions.get("parallel") and not twin.targetoptions.get("parallel")
        assert twin.py_func.__code__ is kernel.py_func.__code__


@pytest.mark.parametrize("batch", [1, 7, 130])
def test_stepping_never_changes_the_thread_count(batch: int) -> None:
    # Numba's and torch's: stepping and observing (updated in place, from scratch, listed rows,
    # a fleet's shared map) with the default threading layer, serial and parallel kernels
    torch = pytest.importorskip("torch")
    before = numba.get_num_threads(), torch.get_num_threads()
    world, _ = rollout(batch, 0)
    world.observe(missions=np.arange(batch))
    fleet = FleetWorld([random_map(30, 34, seed=0)], batch, WorldConfig(budget_steps=20), drones=2)
    fleet.reset(np.arange(batch))
    for _ in range(5):
        fleet.step(np.zeros(fleet.num_missions, dtype=np.int64))
        fleet.observe()
    assert (numba.get_num_threads(), torch.get_num_threads()) == before
