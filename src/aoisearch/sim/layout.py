"""The layout of one mission's state vector: which entries are o_t, V and the offset to T_L.

The world writes the state in this order (``kernels.observe``); the environments' observation
spaces, the ablations, the networks' input sizes and the checkpoint checks read the sizes and
slices from here instead of re-typing ``F + 4`` or ``state_size - 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from aoisearch.config import check_int


@dataclass(frozen=True)
class StateLayout:
    """Names and slices of the state vector of one mission (BRIEF §3).

    - ``footprint``: o_t, the F = (2s+1)^2 detector values of the camera footprint, row-major;
    - ``visits``: V of the left, right, top and bottom neighbours (1 where blocked);
    - ``offset``: the (d_row, d_col) offset from the drone to T_L — navigation only.

    Example:
        >>> StateLayout.of(2, with_offset=True).size, StateLayout.of(2, with_offset=False).size
        (31, 29)
    """

    num_footprint_cells: int
    """F, the length of o_t."""
    with_offset: bool = True
    """Whether the offset to T_L ends the vector (navigation) or not (exploitation, mission)."""

    NUM_NEIGHBOURS: ClassVar[int] = 4
    NUM_OFFSET: ClassVar[int] = 2

    def __post_init__(self) -> None:
        check_int("StateLayout", "num_footprint_cells", self.num_footprint_cells, 1)

    @classmethod
    def of(cls, camera_half_size: int, *, with_offset: bool) -> StateLayout:
        """The layout for a camera of half-size s."""
        return cls((2 * camera_half_size + 1) ** 2, with_offset)

    @property
    def footprint(self) -> slice:
        """o_t."""
        return slice(0, self.num_footprint_cells)

    @property
    def visits(self) -> slice:
        """V of the four neighbours."""
        f = self.num_footprint_cells
        return slice(f, f + self.NUM_NEIGHBOURS)

    @property
    def offset(self) -> slice:
        """The offset to T_L (empty without it)."""
        end = self.visits.stop
        return slice(end, end + (self.NUM_OFFSET if self.with_offset else 0))

    @property
    def size(self) -> int:
        """Length of the vector."""
        return self.offset.stop

    @property
    def names(self) -> tuple[str, ...]:
        """One name per entry: ``o_0 .. o_{F-1}``, ``V_left .. V_bottom``, ``d_row``, ``d_col``."""
        footprint = tuple(f"o_{i}" for i in range(self.num_footprint_cells))
        visits = ("V_left", "V_right", "V_top", "V_bottom")
        return footprint + visits + (("d_row", "d_col") if self.with_offset else ())

    def without_offset(self) -> StateLayout:
        """The same layout cut before the offset (what exploitation sees)."""
        return StateLayout(self.num_footprint_cells, with_offset=False)
