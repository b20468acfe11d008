"""StateLayout names the entries the world writes: o_t, V of the neighbours, the offset to T_L."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.sim import Action, StateLayout, World, WorldConfig
from aoisearch.testing import random_map


@pytest.mark.parametrize("s", [1, 2, 3])
@pytest.mark.parametrize("with_offset", [True, False])
def test_slices_tile_the_vector_and_names_match(s: int, with_offset: bool) -> None:
    layout = StateLayout.of(s, with_offset=with_offset)
    parts = [layout.footprint, layout.visits, layout.offset]
    assert [p.start for p in parts[1:]] == [p.stop for p in parts[:-1]]
    assert parts[0].start == 0 and parts[-1].stop == layout.size == len(layout.names)
    assert layout.size == (2 * s + 1) ** 2 + 4 + (2 if with_offset else 0)
    assert WorldConfig(camera_half_size=s).state_layout(with_offset=with_offset) == layout


def test_the_paper_sizes() -> None:
    layout = WorldConfig().state_layout()
    assert (layout.size, layout.without_offset().size) == (31, 29)
    assert WorldConfig().state_size == 31


def test_the_world_writes_what_the_layout_names() -> None:
    config = WorldConfig(camera_half_size=3)
    layout = config.state_layout()
    world = World([random_map(40, 40, 3)], 1, config)
    world.reset([0], starts=[[20, 20]])
    world.step(np.array([Action.RIGHT]))
    world.step(np.array([Action.LEFT]))  # back at (20, 20): the right neighbour visited once
    state = world.observe().state[0]
    assert state.shape == (layout.size,)
    np.testing.assert_array_equal(state[layout.footprint], world.detector[0, 17:24, 17:24].ravel())
    visits = dict(zip(layout.names[layout.visits], state[layout.visits], strict=True))
    assert visits == {"V_left": 0.0, "V_right": 0.5, "V_top": 0.0, "V_bottom": 0.0}
    np.testing.assert_array_equal(state[layout.offset], world.local_target[0] - world.pos[0])


def test_a_bad_size_is_refused() -> None:
    with pytest.raises(ConfigError, match="num_footprint_cells"):
        StateLayout(0)
