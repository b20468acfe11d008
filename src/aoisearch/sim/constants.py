"""Constants of the world shared by every module: actions, their moves, and map encodings."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Action(IntEnum):
    """The five actions of the drone (BRIEF §2). A move off the allowed area is a hover."""

    FORWARD = 0  # +row
    RIGHT = 1  # +col
    BACK = 2  # -row
    LEFT = 3  # -col
    HOVER = 4


NUM_ACTIONS = len(Action)

# (d_row, d_col) of each action, indexed by the action's value.
ACTION_DELTAS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1], [0, 0]], dtype=np.int64)

# Encoding of the allocentric map M and the egocentric map m_t: a seen cell holds its latest
# detector value in [0, 1]; these sentinels sit outside that range so a network can tell them apart.
UNSEEN_VALUE = -0.5
"""Value of a cell never inside the camera footprint."""
OFF_MAP_VALUE = -1.0
"""Value of an egocentric-map cell that lies outside the map."""
TARGET_VALUE = 2.0
"""Value marking the local target T_L in the egocentric map."""
NOFLY_VALUE = -0.75
"""Value of an egocentric-map cell in a no-fly zone (the drone cannot stand there)."""
DRONE_VALUE = 3.0
"""Value marking the drone's own cell in the egocentric map (when enabled)."""
BLOCKED_NEIGHBOUR_V = 1.0
"""V reported for a neighbour the drone cannot enter (off the allowed area or in a no-fly zone)."""

# Order of the neighbours in the V vector: left, right, top, bottom (BRIEF §3).
NEIGHBOUR_DELTAS = np.array([[0, -1], [0, 1], [-1, 0], [1, 0]], dtype=np.int64)


class EgoMode(IntEnum):
    """When the egocentric map m_t is re-centred on the drone (BRIEF §2)."""

    NAVIGATE = 0  # on reaching the local target T_L
    EXPLOIT = 1  # on leaving the current window
    FOLLOW = 2  # every step (always centred on the drone)
