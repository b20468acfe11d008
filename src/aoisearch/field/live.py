"""On-board mode: the simulator's mission logic fed by a real drone's position and camera.

A :class:`LiveMission` runs on the companion computer. It holds a :class:`~aoisearch.sim.World` of
one mission over a blank map of the field's shape and writes each camera frame's detector values
into that map's footprint *before* the world images it, so the allocentric map, the visit counts,
the region features, the selector and the policy are exactly the simulator's (no second copy of the
mission logic). Fed the simulator's own frames it flies the simulator's path (tested).

Protocol, one step per waypoint:

1. ``start(lat, lon, frame)``: the drone stands over its start cell; returns the first waypoint.
2. ``update(lat, lon, frame)``: the drone has reached the last waypoint returned and took a frame
   there; returns the next waypoint, or ``None`` when the mission is over (return to launch):
   the budget is spent, or, with ``WorldConfig.return_home``, the drone has landed home.

A waypoint is the (lat, lon) of the centre of the cell the action leads to (the same cell again for
a hover or a move blocked at the map's edge or by a no-fly zone). The action is the policy's, as
the world will fly it (:meth:`aoisearch.sim.World.resolve_actions`): with
``WorldConfig(return_home=True, reserve_steps=R)`` the simulator's one return-to-home rule
(:func:`aoisearch.sim.battery.must_return`) turns the drone home when its remaining budget comes
down to the shortest flyable path home plus the reserve, and the mission ends when it lands there.

No-fly zones: give the field's ``nofly`` layer (``aoisearch fly --maps`` passes the map's) and the
world flies around them exactly as in the simulator. A start over a zone, a reported position in
one, or a waypoint that would lie in one is refused with a :class:`~aoisearch.errors.FieldError`
naming the cell and the zone (:func:`aoisearch.field.geofence.describe_zone`).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aoisearch.errors import ConfigError, FieldError
from aoisearch.field.detector import CameraDetector
from aoisearch.field.geo import Placement
from aoisearch.scenario.types import AoiMap
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.constants import ACTION_DELTAS, NUM_ACTIONS
from aoisearch.types import BoolArray, FloatArray, IntArray


class PolicyLike(Protocol):
    """What a mission needs of a policy (``aoisearch.policies.Policy`` satisfies it)."""

    def reset(self, world: World) -> None:
        """Prepare for the missions the world was just reset to."""

    def act(self, world: World) -> IntArray:
        """(B,) actions for the world's current state."""


def resolve_policy(policy: str | PolicyLike, **options: Any) -> PolicyLike:
    """A policy object, built by name through ``aoisearch.policies.make_policy`` if a string.

    Raises:
        ConfigError: the name is unknown, or options are given with a policy object.
    """
    if not isinstance(policy, str):
        if options:
            raise ConfigError(f"policy options {sorted(options)} need a policy name, not an object")
        return policy
    from aoisearch.policies import make_policy

    return make_policy(policy, **options)


class LiveMission:
    """One mission flown by a real drone with the simulator's map, selector and policy.

    Args:
        shape: (H, W) cells of the field.
        geo: where the field's grid lies (cell ↔ lat/lon).
        policy: a policy name for ``aoisearch.policies.make_policy`` or a policy object.
        config: the world's parameters (camera half size, budget, regions, ...).
        detector: the camera detector; default the blue-tarp rule with the config's footprint.
        seed: the mission's seed (the start cell comes from the drone, not from the seed).
        policy_options: keyword options for ``make_policy`` when ``policy`` is a name.
        nofly: (H, W) bool no-fly cells of the field (None: none).

    Raises:
        ConfigError: the detector's footprint differs from the config's 2s+1, or the policy
            reads the ground truth (an oracle: there is none in the field).
    """

    def __init__(
        self,
        shape: tuple[int, int],
        geo: Placement,
        policy: str | PolicyLike,
        config: WorldConfig | None = None,
        *,
        detector: CameraDetector | None = None,
        seed: int = 0,
        policy_options: dict[str, Any] | None = None,
        nofly: BoolArray | None = None,
    ) -> None:
        self.config = config if config is not None else WorldConfig()
        side = self.config.footprint_side
        self.detector = detector if detector is not None else CameraDetector.blue_tarp(side)
        if self.detector.footprint_cells != side:
            raise ConfigError(
                f"the detector's footprint_cells = {self.detector.footprint_cells} differs from "
                f"the world's footprint 2s+1 = {side}; build them with the same camera_half_size"
            )
        self.geo = geo
        self.policy = resolve_policy(policy, **(policy_options or {}))
        if getattr(self.policy, "uses_ground_truth", False):
            raise ConfigError(
                f"policy {getattr(self.policy, 'name', policy)!r} reads the ground truth, which a "
                "real flight does not have; choose a policy that uses only what the drone sees"
            )
        self.seed = int(seed)
        blank = np.zeros(tuple(shape), dtype=np.float32)
        self.nofly = None if nofly is None else np.asarray(nofly)
        field_map = AoiMap(truth=blank, detector=blank.copy(), nofly=self.nofly)
        self.world = World([field_map], 1, self.config)
        self._pending: tuple[int, tuple[int, int]] | None = None
        self._path: list[tuple[int, int]] = []

    # ------------------------------------------------------------------ state
    @property
    def started(self) -> bool:
        """Whether :meth:`start` has been called."""
        return bool(self._path)

    @property
    def done(self) -> bool:
        """Whether the budget is spent (the last answer was ``None``)."""
        return self.started and bool(self.world.done[0])

    @property
    def cell(self) -> tuple[int, int]:
        """The drone's current cell in the mission's map."""
        return int(self.world.pos[0, 0]), int(self.world.pos[0, 1])

    @property
    def returning(self) -> bool:
        """Whether the last waypoint was a step home by the return-to-home rule."""
        return self.started and bool(self.world.returning[0])

    @property
    def landed(self) -> bool:
        """Whether the drone flew home and landed (``WorldConfig.return_home``)."""
        return self.started and bool(self.world.landed[0])

    @property
    def home(self) -> tuple[int, int]:
        """The cell the drone returns to (its start)."""
        return int(self.world.home[0, 0]), int(self.world.home[0, 1])

    @property
    def target_cell(self) -> tuple[int, int] | None:
        """The cell of the waypoint last returned (None before start or when done)."""
        return None if self._pending is None else self._pending[1]

    @property
    def path(self) -> IntArray:
        """(t+1, 2) cells flown so far, the start included."""
        return np.array(self._path, dtype=np.int64).reshape(-1, 2)

    @property
    def known(self) -> FloatArray:
        """(H, W) the allocentric map M (latest detector value per cell, UNSEEN_VALUE elsewhere)."""
        return self.world.known[0]

    # ------------------------------------------------------------------ protocol
    def start(self, lat: float, lon: float, frame: NDArray[np.uint8]) -> tuple[float, float] | None:
        """Begin over the cell containing (lat, lon) with the frame taken there."""
        return self.start_cell(self.geo.cell_of(lat, lon), self.detector.detect(frame))

    def update(
        self, lat: float, lon: float, frame: NDArray[np.uint8]
    ) -> tuple[float, float] | None:
        """The drone reached the last waypoint (at lat, lon) and took ``frame``; the next one."""
        return self.advance(self.geo.cell_of(lat, lon), self.detector.detect(frame))

    def start_cell(self, cell: tuple[int, int], values: ArrayLike) -> tuple[float, float] | None:
        """:meth:`start` in cells, with the footprint's detector values already computed.

        Raises:
            FieldError: the cell is outside the area where the footprint stays on the map.
        """
        cell = self.check_cell(cell)
        self._write(cell, values)
        self.world.reset([self.seed], [0], starts=[cell])
        self.policy.reset(self.world)
        self._path = [cell]
        return self._decide()

    def advance(self, cell: tuple[int, int], values: ArrayLike) -> tuple[float, float] | None:
        """:meth:`update` in cells, with the footprint's detector values already computed.

        Raises:
            FieldError: not started, already done, or the drone is not at the waypoint's cell.
        """
        if self._pending is None:
            raise FieldError(
                "the mission is done; fly home" if self.started else "call start() before update()"
            )
        action, expected = self._pending
        cell = (int(cell[0]), int(cell[1]))
        if cell != expected:
            raise FieldError(
                f"the drone is over cell {cell} but the mission's waypoint is cell {expected}; "
                "wait until the vehicle has reached the waypoint before feeding the frame"
            )
        self._write(expected, values)
        self.world.step(np.array([action], dtype=np.int64))
        assert self.cell == expected, (self.cell, expected)  # the move rule below = the kernel's
        self._path.append(expected)
        return self._decide()

    def check_cell(self, cell: tuple[int, int]) -> tuple[int, int]:
        """The cell as ints, if the drone may start there (its footprint stays on the map).

        Raises:
            FieldError: the cell is outside that area.
        """
        r, c = int(cell[0]), int(cell[1])
        zone = self._zone_of((r, c))
        if zone is not None:
            raise FieldError(
                f"the drone is over cell ({r}, {c}) in {zone}; fly it out of the zone (a geofence "
                "with the zones as exclusion polygons: `aoisearch plan` writes one)"
            )
        if not self.world.is_flyable(np.array([[r, c]]), [0])[0]:
            r0, r1, c0, c1 = self.world.allowed_box
            raise FieldError(
                f"the drone is over cell ({r}, {c}), where it may not fly: outside the area where "
                f"its footprint stays on the {self.world.height} x {self.world.width} map (rows "
                f"{r0}..{r1}, cols {c0}..{c1}); fly it over the field, or check the origin, cell "
                "size and heading"
            )
        return r, c

    def check_target(self, cell: tuple[int, int]) -> tuple[int, int]:
        """The cell as ints, if a waypoint may be sent there.

        Raises:
            FieldError: the cell lies in a no-fly zone (the message names the zone) or where the
                drone may not fly.
        """
        r, c = int(cell[0]), int(cell[1])
        zone = self._zone_of((r, c))
        if zone is not None or not self.world.is_flyable(np.array([[r, c]]), [0])[0]:
            where = zone if zone is not None else "a cell where the drone may not fly"
            raise FieldError(
                f"refusing the waypoint at cell ({r}, {c}), from cell {self.cell}: it lies in "
                f"{where}; no target inside a no-fly zone is ever sent"
            )
        return r, c

    def _zone_of(self, cell: tuple[int, int]) -> str | None:
        if self.nofly is None:
            return None
        r, c = cell
        height, width = self.nofly.shape
        if not (0 <= r < height and 0 <= c < width and self.nofly[r, c]):
            return None
        from aoisearch.field.geofence import describe_zone

        return describe_zone(self.nofly, cell)

    # ------------------------------------------------------------------ internals
    def _write(self, cell: tuple[int, int], values: ArrayLike) -> None:
        """Put the footprint's detector values where the world will image them."""
        side, s = self.config.footprint_side, self.config.camera_half_size
        vals = np.asarray(values, dtype=np.float32)
        if vals.shape != (side, side) or not np.isfinite(vals).all():
            raise FieldError(f"footprint values must be finite ({side}, {side}); got {vals.shape}")
        if vals.min() < 0.0 or vals.max() > 1.0:
            raise FieldError(
                f"footprint values must lie in [0, 1], got [{vals.min()}, {vals.max()}]"
            )
        r, c = cell
        window = (0, slice(r - s, r + s + 1), slice(c - s, c + s + 1))
        self.world.detector[window] = vals
        self.world.truth[window] = vals  # no truth in the field: metrics are against the detector

    def _decide(self) -> tuple[float, float] | None:
        if self.world.done[0]:
            self._pending = None
            return None
        action = int(np.asarray(self.policy.act(self.world)).reshape(-1)[0])
        if not 0 <= action < NUM_ACTIONS:
            raise FieldError(f"the policy returned action {action}; expected 0..{NUM_ACTIONS - 1}")
        action = int(self.world.resolve_actions(np.array([action], dtype=np.int64))[0])
        target = self.check_target(self._destination(action))
        self._pending = (action, target)
        return self.geo.centre_latlon(*target)

    def _destination(self, action: int) -> tuple[int, int]:
        # The world's move rule (its action mask): a move onto a cell that is not flyable is a
        # hover. The waypoint is needed before the step, since the frame is taken there.
        r, c = self.cell
        if not self.world.action_mask()[0, action]:
            return r, c
        return r + int(ACTION_DELTAS[action, 0]), c + int(ACTION_DELTAS[action, 1])
