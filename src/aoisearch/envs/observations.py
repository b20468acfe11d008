"""Observation spaces and fresh observation arrays shared by the three tasks.

Layout of one mission's observation (s = camera half-size, F = (2s+1)^2, E = (2s+1)^2 on a side):

- ``state`` float32 ``(F + 6,)`` for navigation: o_t (F detector values of the footprint,
  row-major), V of the left, right, top and bottom neighbours (1 where blocked), and the
  (d_row, d_col) offset from the drone to T_L; ``(F + 4,)`` without the offset for exploitation
  and the mission (names and slices: :class:`aoisearch.sim.StateLayout`).
- ``ego`` float32 ``(E, E)``: the egocentric map m_t, a window of the allocentric map M: detector
  values in [0, 1], ``UNSEEN_VALUE`` (-0.5) for cells never imaged, ``OFF_MAP_VALUE`` (-1) off the
  map, ``TARGET_VALUE`` (2) on T_L (navigation only), ``DRONE_VALUE`` (3) on the drone.
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from aoisearch.envs.config import AblationConfig
from aoisearch.sim import World
from aoisearch.sim.constants import DRONE_VALUE, OFF_MAP_VALUE, TARGET_VALUE
from aoisearch.sim.world import Observation
from aoisearch.types import FloatArray, IntArray


def state_space(world: World, with_offset: bool) -> spaces.Box:
    """Box of the state vector (see the module docstring), with exact per-entry bounds."""
    layout = world.config.state_layout(with_offset=with_offset)
    low = [0.0] * layout.offset.start
    high = [1.0] * layout.offset.start
    if with_offset:
        low += [-(world.height - 1.0), -(world.width - 1.0)]
        high += [world.height - 1.0, world.width - 1.0]
    return spaces.Box(np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32)


def ego_space(world: World) -> spaces.Box:
    """Box of the egocentric map m_t."""
    e = world.config.ego_side
    high = max(DRONE_VALUE, TARGET_VALUE)
    return spaces.Box(OFF_MAP_VALUE, high, shape=(e, e), dtype=np.float32)


_WRITE_FRESH_FROM = 64
"""With ``window_moves``, batches from this size on have the world write fresh arrays: copying
its buffers would cost more than updating them saves. Smaller batches still copy (the copy is
cheaper than the Python of handing the world fresh arrays)."""


def writes_fresh(world: World, *, window_moves: bool, copy: bool) -> bool:
    """Whether :func:`observe_fresh` has the world write new arrays instead of bringing its own
    buffers up to date and copying them (``window_moves`` and ``copy`` at large batches)."""
    return window_moves and copy and world.num_missions >= _WRITE_FRESH_FROM


def observe_fresh(
    world: World,
    ablation: AblationConfig,
    *,
    with_offset: bool,
    show_target: bool,
    missions: IntArray | None = None,
    window_moves: bool = False,
    copy: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """(state, ego) of every mission (or of ``missions``, one row each) in new arrays.

    Of every mission: a copy of the world's own buffers, which it updates in place
    (:meth:`World.observe`; a few cells per mission while m_t stays put); of listed missions,
    or with ``window_moves`` at large batches: the world writes into the new arrays.

    Args:
        world: the batched world.
        ablation: ``no_visits`` zeroes the neighbours' V, ``no_ego_map`` zeroes m_t;
            ``binary_visits`` over a graded world turns every visited neighbour's n / (n + 1) into
            1 (what a binary world gives), so a binary-V policy can fly in the common world.
        with_offset: keep the offset to T_L at the end of the state.
        show_target: mark T_L in m_t (else the cell shows the map's value: the world writes
            no mark, :meth:`World.observe`).
        missions: (n,) indices of the missions to observe (row i is mission ``missions[i]``);
            default all, in order.
        window_moves: m_t moves with the drone every step (a task that never sets a target:
            its missions keep :attr:`EgoMode.FOLLOW`); large batches then have the world write
            the new arrays directly, as bringing its own buffers up to date would rewrite every
            window anyway (with ``copy=False`` the world's own buffers, written in place).
        copy: False: where the world's own (read-only) buffers need no change -- no ablation
            -- hand them out as they are instead of a copy
            (overwritten by the world's next observation; a vector env's ``copy=False``).
    """
    c = world.config
    layout = c.state_layout(with_offset=with_offset)
    fresh = writes_fresh(world, window_moves=window_moves, copy=copy)
    if missions is None and not fresh:
        # the world brings its own buffers up to date (a few cells per mission; a moved window
        # written again, into the same buffer: no new arrays where nothing is copied)
        own = world.observe(show_target=show_target)  # T_L's mark written or not
        binary = ablation.binary_visits and c.visit_encoding != "binary"
        state = own.state if with_offset else own.state[:, : layout.size]
        if copy or ablation.no_visits or binary:
            state = state.copy()
        ego = own.ego
        if copy or ablation.no_ego_map:
            ego = ego.copy()
    else:
        idx = (
            np.arange(world.num_missions, dtype=np.int64)
            if missions is None
            else np.ascontiguousarray(missions, dtype=np.int64).reshape(-1)
        )
        n = idx.size
        out = Observation(
            state=np.empty((n, c.state_size), dtype=np.float32),
            ego=np.empty((n, c.ego_side, c.ego_side), dtype=np.float32),
        )
        world.observe(out=out, missions=idx, show_target=show_target)
        state, ego = out.state, out.ego
        if not with_offset:
            state = np.ascontiguousarray(state[:, : layout.size])
    if ablation.no_visits:
        state[:, layout.visits] = 0.0
    elif ablation.binary_visits and c.visit_encoding != "binary":
        visits = state[:, layout.visits]
        visits[visits > 0.0] = 1.0  # graded V is 0 unvisited, >= 0.5 visited, 1 blocked
    if ablation.no_ego_map:
        ego[...] = 0.0
    return state, ego
