"""Presets: names, lookups, and that each preset differs from the others the way it should."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.scenario import PRESETS, GeneratorConfig, generate_maps, get_preset, preset_names
from aoisearch.scenario.presets import default_count

NUM_MAPS = 20


def aoi_fractions(name: str) -> np.ndarray:
    return np.array([m.aoi_fraction() for m in generate_maps(PRESETS[name], NUM_MAPS, seed=0)])


def top_region_share(name: str) -> float:
    """Mean share of the AoI cells that lie in the 3 richest of the 3 x 3 regions (60 x 60)."""
    shares = []
    for m in generate_maps(PRESETS[name], NUM_MAPS, seed=0):
        per_region = (m.truth > 0.5).reshape(3, 60, 3, 60).sum(axis=(1, 3)).ravel()
        shares.append(np.sort(per_region)[::-1][:3].sum() / max(per_region.sum(), 1))
    return float(np.mean(shares))


def test_names_and_lookup() -> None:
    names = preset_names()
    assert {"paper", "uniform", "clustered", "sparse", "mining"} <= set(names)
    assert get_preset("paper") == GeneratorConfig()
    assert default_count("paper") == 20 and default_count("mining") == 5
    with pytest.raises(ConfigError, match="unknown preset 'nope'; choose one of paper"):
        get_preset("nope")
    with pytest.raises(ConfigError, match=r"real data.*load_maps"):
        get_preset("mining")


def test_paper_aoi_fraction_is_in_the_target_band() -> None:
    fractions = aoi_fractions("paper")
    print(f"paper AoI fraction {fractions.mean():.4f} +- {fractions.std():.4f}")
    assert 0.05 <= fractions.mean() <= 0.15
    assert fractions.min() > 0.02


def test_sparse_has_less_aoi_and_uniform_the_same_amount() -> None:
    paper, sparse, uniform = (
        aoi_fractions("paper"),
        aoi_fractions("sparse"),
        aoi_fractions("uniform"),
    )
    assert sparse.mean() < 0.6 * paper.mean()
    assert uniform.mean() == pytest.approx(paper.mean(), rel=0.3)


def test_clustered_is_more_concentrated_than_uniform() -> None:
    uniform, paper, clustered = (top_region_share(n) for n in ("uniform", "paper", "clustered"))
    print(f"top-3-region share: uniform {uniform:.3f} paper {paper:.3f} clustered {clustered:.3f}")
    assert uniform < paper < clustered
    assert clustered - uniform > 0.15
