"""Env-steps per second of the batched world on 180 x 180 maps.

Times stepping alone and stepping with both sub-policies' observations for B = 1, 64, 1024 (the
missions' m_t follows the drone, as after a reset; then B = 1024 on navigation legs, where m_t
stays put and the world updates its observations in place; with no-fly zones; with
return-to-home; and 1,024 drones as 256 missions x 4 drones sharing their maps, a ``FleetWorld``,
against 1,024 single drones in interleaved chunks, m_t following the drones and on legs),
after a warm-up so Numba compilation is not counted. Prints a table whose last line reads
``B=1024 with observations: N env-steps/s`` and writes ``benchmarks/results/world_step.json``
stamped with the git revision and the load average.

``--clock cpu`` divides by the process's CPU time (every thread's) instead of the wall clock:
env-steps per CPU-second, which holds on a shared, loaded machine where wall figures do not
(it counts both threads of a parallel kernel, so an idle two-core machine's wall rate is at most
twice it); it writes ``world_step_cpu.json``. Compare only figures of one clock.

Run: ``.venv/bin/python benchmarks/world_step.py [--seconds S] [--clock wall|cpu]``
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from _common import machine_stamp, write_json
from aoisearch.scenario import generate_maps, get_preset
from aoisearch.sim import EgoMode, World, WorldConfig
from aoisearch.sim.fleet import FleetWorld

BATCHES = (1, 64, 1024)
CLOCK = time.perf_counter
"""The clock of every figure (``--clock cpu``: time.process_time)."""


def _rate(world: World, actions: np.ndarray, observe: bool, seconds: float) -> float:
    """Env-steps/s over repeated passes of ``actions`` until ``seconds`` have elapsed."""
    batch = world.num_missions
    steps = 0
    start = CLOCK()
    while True:
        for row in actions:
            world.step(row)
            if observe:
                world.observe()
        steps += actions.shape[0] * batch
        if world.done.any():  # a spent mission does no work: start it again (not timed away)
            world.reset(world.seeds[world.lead] if isinstance(world, FleetWorld) else world.seeds)
        elapsed = CLOCK() - start
        if elapsed >= seconds:
            return steps / elapsed


def _interleaved(worlds: dict[str, World], actions: np.ndarray, seconds: float) -> dict[str, float]:
    """Median env-steps/s of each world over short chunks taken in turn for ``seconds`` in all.

    Each chunk steps and observes every row of ``actions``. Taking the worlds in turn exposes
    them to the same load (on a shared machine the memory bandwidth a B = 1,024 world needs
    varies from second to second), so their ratio holds where figures measured one after the
    other do not.
    """
    rates: dict[str, list[float]] = {name: [] for name in worlds}
    start = time.perf_counter()
    while time.perf_counter() - start < seconds or not all(rates.values()):
        for name, world in worlds.items():
            rates[name].append(_rate(world, actions, True, 0.0))
    return {name: float(np.median(r)) for name, r in rates.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="time per measurement")
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.perf_counter if args.clock == "wall" else time.process_time
    load = os.getloadavg()[0]
    maps = generate_maps(get_preset("paper"), 8, seed=0)
    # The paper's budget, with the per-step history recorded (part of the world's work).
    config = WorldConfig()
    rng = np.random.default_rng(0)
    rows = []
    for batch in BATCHES:
        world = World(maps, batch, config)
        world.reset(np.arange(batch))
        actions = rng.integers(0, 5, size=(max(20, 4_000 // batch), batch))
        world.step(actions[0])  # warm-up: compile or load the cached kernels
        world.observe()
        for observe in (False, True):
            rows.append(
                {
                    "batch": batch,
                    "observations": observe,
                    "rate": _rate(world, actions, observe, args.seconds),
                }
            )
    # the same B = 1024 run with observations while every mission flies a navigation leg (as in
    # Navigate-v1 and Exploit-v1): m_t stays put until T_L is reached (or left), and the world
    # updates its own observation buffers instead of rewriting each window
    legs = World(maps, 1024, config)
    legs.reset(np.arange(1024))
    legs.set_targets(rng.integers(0, legs.segmentation.num_regions, 1024), EgoMode.NAVIGATE)
    actions = rng.integers(0, 5, size=(20, 1024))
    legs.step(actions[0])
    legs.observe()
    legs_rate = _rate(legs, actions, True, args.seconds)
    del legs
    # the same B = 1024 run with observations over maps with no-fly zones (the `nofly` preset)
    zoned = World(generate_maps(get_preset("nofly"), 8, seed=0), 1024, config)
    zoned.reset(np.arange(1024))
    zoned.step(actions[0])
    zoned.observe()
    zones_rate = _rate(zoned, actions, True, args.seconds)
    # the same B = 1024 run with observations and return-to-home on (sim/battery.py): the rule
    # is checked before every step (it fires only near the end of a budget, not in these passes)
    homing = World(maps, 1024, replace(config, return_home=True, reserve_steps=100))
    homing.reset(np.arange(1024))
    homing.step(actions[0])
    homing.observe()
    homing_rate = _rate(homing, actions, True, args.seconds)
    # 1,024 drones as 256 missions x 4 drones sharing each mission's map (sim/fleet.py), against
    # 1,024 single drones, m_t following the drones and on navigation legs, in interleaved chunks
    pair: dict[str, World] = {}
    for name in ("single", "fleet", "single legs", "fleet legs"):
        w = (
            FleetWorld(maps, 256, config, drones=4)
            if "fleet" in name
            else World(maps, 1024, config)
        )
        w.reset(np.arange(256 if "fleet" in name else 1024))
        if "legs" in name:
            w.set_targets(rng.integers(0, w.segmentation.num_regions, 1024), EgoMode.NAVIGATE)
        w.step(actions[0])
        w.observe()
        pair[name] = w
    paired = _interleaved(pair, actions, 4 * args.seconds)
    fleet_rate, fleet_legs_rate = paired["fleet"], paired["fleet legs"]
    unit = "env-steps/s" if args.clock == "wall" else "env-steps/CPU-s"
    print(f"{'B':>6} {'observations':>13} {unit:>16}")
    for row in rows:
        print(f"{row['batch']:>6} {row['observations']!s:>13} {row['rate']:>16,.0f}")
    name = "world_step.json" if args.clock == "wall" else "world_step_cpu.json"
    out = Path(__file__).parent / "results" / name
    record = {
        **machine_stamp(load),
        "machine": platform.processor() or platform.machine(),
        "clock": args.clock,
        "results": rows,
    }
    record["navigate_legs_1024_observations"] = legs_rate
    record["nofly_1024_observations"] = zones_rate
    record["fleet_256x4_observations"] = fleet_rate
    record["return_home_1024_observations"] = homing_rate
    record["fleet_vs_single_interleaved"] = paired
    write_json(out, record)
    last = next(r for r in rows if r["batch"] == 1024 and r["observations"])
    drone_unit = unit.replace("env", "drone")
    print(
        f"256 missions x 4 drones with observations: {int(fleet_rate)} {drone_unit} "
        f"({paired['single'] / fleet_rate:.2f}x slower than B=1024 single drones, interleaved)"
    )
    print(
        f"256 missions x 4 drones with observations, navigation legs: {int(fleet_legs_rate)} "
        f"{drone_unit} ({paired['single legs'] / fleet_legs_rate:.2f}x slower than B=1024 "
        "single drones, interleaved)"
    )
    print(f"B=1024 with observations, navigation legs: {int(legs_rate)} {unit}")
    print(f"B=1024 with observations, nofly maps (zones): {int(zones_rate)} {unit}")
    print(f"B=1024 with observations, return-to-home on: {int(homing_rate)} {unit}")
    print(f"B=1024 with observations: {int(last['rate'])} {unit}")


if __name__ == "__main__":
    main()
