"""Flight plans for K vehicles: one mission of K drones flown in the simulator, one plan each.

The mission is flown by a :class:`~aoisearch.sim.fleet.FleetWorld` of one mission and K drones
sharing its map (the method's K-drone form). Each vehicle's path (up to its last move, then the
shortest flyable path home: :func:`aoisearch.field.simulate.path_home`) becomes its own plan,
written by :func:`aoisearch.field.flightplan.write_plan` as ``STEM_vehicleK.plan`` and
``STEM_vehicleK.waypoints``, where K = 1, 2, ... is the vehicle id (the MAVLink system id to load
it onto). Each vehicle takes off from its own start cell (its home).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from aoisearch.errors import ConfigError
from aoisearch.field.flightplan import FlightPlan, plan_from_path, write_plan
from aoisearch.field.geo import Placement
from aoisearch.field.live import PolicyLike, resolve_policy
from aoisearch.field.simulate import path_home
from aoisearch.sim import WorldConfig
from aoisearch.sim.fleet import FleetWorld, check_drones
from aoisearch.sim.world import MapLike
from aoisearch.types import IntArray


@dataclass(frozen=True)
class FleetMission:
    """The paths and final metrics of one simulated mission of K drones."""

    paths: IntArray  # (T+1, K, 2) cells flown by each drone, the starts included
    aoi_coverage: float  # the mission's: truth mass imaged by any drone / truth mass of the map
    imaged_area: float  # fraction of the cells imaged by any drone
    overlap: float  # fraction of the imaged cells that more than one drone imaged
    steps: int  # wall-clock steps (each drone took this many actions)


def parse_starts(text: str | None, drones: int) -> IntArray | None:
    """``R,C;R,C;...`` -> (K, 2) start cells, one per vehicle (None: the seeded draw).

    Raises:
        ConfigError: not one ``ROW,COL`` per vehicle.
    """
    if text is None:
        return None
    parts = [p for p in text.split(";") if p.strip()]
    if len(parts) != drones:
        raise ConfigError(
            f"--starts gives {len(parts)} start cell(s) for {drones} vehicles: give one ROW,COL "
            f"per vehicle, separated by ';' (e.g. {';'.join(['20,20'] * drones)}), or leave "
            "--starts out for the seeded draw"
        )
    cells = []
    for part in parts:
        values = part.split(",")
        try:
            if len(values) != 2:
                raise ValueError
            cells.append([int(v.strip()) for v in values])
        except ValueError:
            raise ConfigError(
                f"--starts: each vehicle's start must look like ROW,COL (e.g. 20,20); got {part!r}"
            ) from None
    return np.asarray(cells, dtype=np.int64)


def simulate_fleet(
    maps: Sequence[MapLike],
    policy: str | PolicyLike,
    config: WorldConfig | None = None,
    *,
    drones: int,
    seed: int = 0,
    map_index: int = 0,
    starts: ArrayLike | None = None,
) -> FleetMission:
    """Fly one mission of ``drones`` drones over ``maps[map_index]`` with ``policy``."""
    config = config if config is not None else WorldConfig()
    K = check_drones(drones)
    world = FleetWorld(list(maps), 1, config, drones=K)
    agent = resolve_policy(policy)
    given = None if starts is None else np.asarray(starts, dtype=np.int64).reshape(1, K, 2)
    world.reset([seed], [map_index], starts=given)
    agent.reset(world)
    paths = [world.pos.copy()]
    while not world.done.all():
        world.step(np.asarray(agent.act(world), dtype=np.int64).reshape(K))
        paths.append(world.pos.copy())
    return FleetMission(
        paths=np.array(paths, dtype=np.int64),
        aoi_coverage=float(world.mission_coverage[0]),
        imaged_area=float(world.imaged_area[0]),
        overlap=float(world.overlap_fraction[0]),
        steps=int(world.mission_steps[0]),
    )


def vehicle_plan_path(out: str | Path, vehicle: int) -> Path:
    """``STEM_vehicleK.plan`` beside ``out`` (``STEM.plan``) for vehicle id K (1, 2, ...)."""
    out = Path(out)
    return out.with_name(f"{out.stem}_vehicle{vehicle}{out.suffix}")


def write_fleet_plans(
    out: str | Path,
    mission: FleetMission,
    maps: Sequence[MapLike],
    config: WorldConfig,
    geo: Placement,
    altitude_m: float,
    **plan_options: Any,
) -> list[tuple[int, FlightPlan, list[Path]]]:
    """Write one plan (and WPL file) per vehicle; return (vehicle id, plan, files) of each.

    Each vehicle's plan flies its path up to its last move, then home to its own start cell
    (``plan_options``: :func:`aoisearch.field.flightplan.plan_from_path`'s keywords).
    """
    out = Path(out)
    if out.suffix != ".plan":
        raise ConfigError(f"a QGroundControl plan file must end in .plan, got {str(out)!r}")
    written = []
    home_config = dataclasses.replace(config, record_history=False)
    for k in range(mission.paths.shape[1]):
        path = mission.paths[:, k]
        moved = np.flatnonzero(np.any(path[1:] != path[:-1], axis=1))
        flown = path[: (int(moved[-1]) + 1 if moved.size else 0) + 1]
        home = path_home(maps, flown[-1], flown[0], home_config)
        plan = plan_from_path(np.concatenate([flown, home[1:]]), geo, altitude_m, **plan_options)
        written.append((k + 1, plan, write_plan(vehicle_plan_path(out, k + 1), plan)))
    return written
