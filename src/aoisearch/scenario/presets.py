"""Named scenario sets: generator presets and the real-data ``mining`` set.

Generator presets (AoI fractions = cells with truth > 0.5, mean over 20 maps from seed 0 at
180 × 180; regenerate with ``aoisearch scenario generate``):

- ``paper`` — the paper-like default (``GeneratorConfig()``): the authors' 15 real features, 7
  false positives, 45 occluders, salt-and-pepper 0.04, blur σ = 1, sigmoid; real features in 3
  normal clusters (σ = 8 % of the side), so AoI concentrates in a few of the 3 × 3 regions and an
  adaptive search can profit. About 7 % AoI cells.
- ``uniform`` — ``paper`` with the real features placed uniformly: the same amount of AoI, spread
  out, where adaptive search has little to exploit.
- ``clustered`` — ``paper`` with 2 tight clusters (σ = 5 % of the side): AoI is more concentrated.
- ``sparse`` — ``paper`` with 5 real features instead of 15: about a third of the AoI.
- ``nofly`` — ``paper`` with 8 rectangular no-fly zones (sides 15–40 reference cells, the
  top-left start square kept clear, pockets they cut off filled in): about 15 % of the map is
  closed to flight, and every method has to route around it.
- ``clean`` — ``paper`` without any detector error (no false positives, occluders, noise or blur):
  the detector equals the truth up to the sigmoid; for debugging and learning tests.

Real-data preset:

- ``mining`` — five non-overlapping 8 × 8 km windows of the packaged Madre de Dios 2024 mining
  polygons (Earth Genome, CC BY 4.0), stratified across mined fractions of 3–30 % (24, 15, 9.4, 6.0
  and 3.9 % of the area: real survey areas hold far less mining than its densest spots), rasterised
  to 180 × 180 cells (≈ 44 m) as stand-ins for the paper's five Peruvian regions; cell value =
  fraction of the cell that is mined; detector = truth. See :mod:`aoisearch.scenario.mining`.
- ``mining-dense`` — the first round's ``mining``: the five densest windows (46–64 % mined), where
  every method's job is close to full coverage.
"""

from __future__ import annotations

import dataclasses

from aoisearch.config import check_int
from aoisearch.errors import ConfigError
from aoisearch.scenario.generator import GeneratorConfig, generate_maps
from aoisearch.scenario.types import AoiMap

_PAPER = GeneratorConfig()

PRESETS: dict[str, GeneratorConfig] = {
    "paper": _PAPER,
    "uniform": dataclasses.replace(_PAPER, placement="uniform"),
    "clustered": dataclasses.replace(_PAPER, num_clusters=2, cluster_spread=0.05),
    "sparse": dataclasses.replace(_PAPER, num_objects=5),
    "nofly": dataclasses.replace(_PAPER, num_nofly_zones=8),
    "clean": dataclasses.replace(
        _PAPER,
        num_false_positives=0,
        num_false_negatives=0,
        salt_pepper_density=0.0,
        blur_sigma=0.0,
    ),
}

#: One line per preset, for ``aoisearch scenario presets``.
PRESET_SUMMARIES: dict[str, str] = {
    "paper": "paper-like default: 15 features in 3 clusters, authors' detector noise (~7 % AoI)",
    "uniform": "paper with features placed uniformly (same AoI, spread out)",
    "clustered": "paper with 2 tight clusters (AoI more concentrated)",
    "sparse": "paper with 5 features instead of 15 (about a third of the AoI)",
    "nofly": "paper with 8 rectangular no-fly zones (~15 % of the map closed to flight)",
    "clean": "paper without detector errors (detector = sigmoid of truth)",
    "mining": "5 8 x 8 km windows of Madre de Dios 2024 mining, 3-30 % mined (Earth Genome)",
    "mining-dense": "the 5 densest 8 x 8 km windows of Madre de Dios 2024 mining (46-64 % mined)",
}

#: Presets built from real data rather than the generator.
REAL_PRESETS: tuple[str, ...] = ("mining", "mining-dense")

#: Real-data preset -> its window selection (:data:`aoisearch.scenario.mining.SELECTIONS`).
_SELECTION = {"mining": "stratified", "mining-dense": "dense"}

#: How many maps a preset gives when no count is asked for (20 = the paper's test maps).
DEFAULT_COUNT = 20


def preset_names() -> tuple[str, ...]:
    """Every preset name: the generator presets, then the real-data ones."""
    return (*PRESETS, *REAL_PRESETS)


def get_preset(name: str) -> GeneratorConfig:
    """The generator config of preset ``name``.

    Raises:
        ConfigError: ``name`` is not a generator preset (``mining`` is real data: load it with
            ``load_maps("mining")``); the message lists the allowed names.
    """
    if name in PRESETS:
        return PRESETS[name]
    if name in REAL_PRESETS:
        raise ConfigError(
            f"preset {name!r} is built from real data and has no generator config; load its "
            f"maps with aoisearch.scenario.load_maps({name!r}); generator presets: "
            f"{', '.join(PRESETS)}"
        )
    raise ConfigError(f"unknown preset {name!r}; choose one of {', '.join(preset_names())}")


def default_count(name: str) -> int:
    """How many maps preset ``name`` gives by default (all 5 windows for ``mining``)."""
    if name in REAL_PRESETS:
        from aoisearch.scenario.mining import NUM_WINDOWS

        return NUM_WINDOWS
    get_preset(name)
    return DEFAULT_COUNT


def preset_maps(name: str, *, count: int | None = None, seed: int = 0) -> list[AoiMap]:
    """The maps of preset ``name``: ``count`` generated maps from ``seed``, or the mining windows.

    Raises:
        ConfigError: unknown name, bad count, or more mining maps asked for than there are.
    """
    if count is None:
        count = default_count(name)
    check_int("preset_maps", "count", count, 0, 1_000_000)
    if name in REAL_PRESETS:
        from aoisearch.scenario.mining import NUM_WINDOWS, load_mining_maps

        if count > NUM_WINDOWS:
            raise ConfigError(f"preset {name!r} has {NUM_WINDOWS} maps; asked for {count}")
        return load_mining_maps(selection=_SELECTION[name])[:count]
    return generate_maps(get_preset(name), count, seed, prefix=name)
