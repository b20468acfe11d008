"""Scenarios: generated AoI maps, imported imagery, and the one map format they share.

Quick use::

    from aoisearch.scenario import load_maps, generate_map, get_preset

    maps = load_maps("paper", count=20, seed=1)     # 20 generated test maps
    mining = load_maps("mining")                    # the 5 real-data windows
    one = generate_map(get_preset("clustered"), seed=7)

Every map is an :class:`AoiMap` (``truth`` and ``detector`` float32 (H, W) grids in [0, 1] and a
JSON-able ``meta``), stored as ``.npz`` by :func:`save_map`. This package never imports ``sim/``,
gymnasium or torch; the geospatial importers need the ``geo`` extra only when called.
"""

from __future__ import annotations

from aoisearch.scenario.generator import GeneratorConfig, generate_map, generate_maps, map_seed
from aoisearch.scenario.geo import import_geojson, import_geotiff
from aoisearch.scenario.imagery import (
    AUTHORS_RED_RGB_BOX,
    BLUE_TARP_HSV_BOX,
    cell_fractions,
    hsv_box_mask,
    import_image,
    rgb_box_mask,
    rgb_to_hsv_opencv,
)
from aoisearch.scenario.io import load_map, load_maps, save_map
from aoisearch.scenario.presets import PRESETS, get_preset, preset_maps, preset_names
from aoisearch.scenario.resources import data_path
from aoisearch.scenario.types import AOI_THRESHOLD, AoiMap, stack_maps

__all__ = [
    "AOI_THRESHOLD",
    "AUTHORS_RED_RGB_BOX",
    "BLUE_TARP_HSV_BOX",
    "PRESETS",
    "AoiMap",
    "GeneratorConfig",
    "cell_fractions",
    "data_path",
    "generate_map",
    "generate_maps",
    "get_preset",
    "hsv_box_mask",
    "import_geojson",
    "import_geotiff",
    "import_image",
    "load_map",
    "load_maps",
    "map_seed",
    "preset_maps",
    "preset_names",
    "rgb_box_mask",
    "rgb_to_hsv_opencv",
    "save_map",
    "stack_maps",
]
