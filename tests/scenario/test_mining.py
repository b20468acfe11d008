"""The mining preset: the packaged cache equals a rebuild, and the windows are what they claim."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.scenario import load_maps
from aoisearch.scenario.mining import (
    NUM_WINDOWS,
    TRAIN_ROUNDS,
    WINDOW_KM,
    build_mining_preset,
    load_mining_maps,
)

shapely = pytest.importorskip("shapely")
pyproj = pytest.importorskip("pyproj")
pytest.importorskip("rasterio")


@pytest.mark.parametrize("selection", ["stratified", "dense", "train"])
def test_cache_equals_a_rebuild(selection: str) -> None:
    cached = load_mining_maps(selection=selection)
    rebuilt = build_mining_preset(write=False, selection=selection)
    count = 52 if selection == "train" else NUM_WINDOWS
    assert len(cached) == len(rebuilt) == count
    for old, new in zip(cached, rebuilt, strict=True):
        assert np.array_equal(old.truth, new.truth)
        assert old.meta == new.meta


@pytest.mark.parametrize(
    ("preset", "low", "high"), [("mining", 0.03, 0.30), ("mining-dense", 0.3, 0.8)]
)
def test_windows_are_in_range_ordered_and_disjoint(preset: str, low: float, high: float) -> None:
    maps = load_maps(preset)
    for rank, m in enumerate(maps, start=1):
        print(
            f"{m.meta['name']}: lon {m.meta['window']['lon']}, lat {m.meta['window']['lat']}, "
            f"AoI cells {m.aoi_fraction():.3f}, covered {float(m.truth.mean()):.3f}"
        )
        assert m.shape == (180, 180) and m.meta["rank"] == rank
        assert np.array_equal(m.detector, m.truth)
        assert m.meta["window"]["km"] == WINDOW_KM
        assert low < m.aoi_fraction() < high
    covered = [float(m.truth.mean()) for m in maps]
    assert covered == sorted(covered, reverse=True)
    if preset == "mining":  # one window per log-spaced stratum of 3-30 %
        strata = np.digitize(covered, np.geomspace(0.03, 0.30, NUM_WINDOWS + 1))
        assert sorted(strata.tolist()) == list(range(1, NUM_WINDOWS + 1))
    # The windows' outlines in lon/lat (each from its own projection) must not overlap.
    outlines = []
    for m in maps:
        w = m.meta["window"]
        back = pyproj.Transformer.from_crs(m.meta["projection"], "EPSG:4326", always_xy=True)
        h = 500.0 * w["km"]
        xs, ys = back.transform([-h, h, h, -h], [-h, -h, h, h])
        outlines.append(shapely.Polygon(zip(xs, ys, strict=True)))
    for i in range(len(outlines)):
        for j in range(i + 1, len(outlines)):
            assert outlines[i].intersection(outlines[j]).area == 0.0


def _outline(m) -> object:
    w = m.meta["window"]
    back = pyproj.Transformer.from_crs(m.meta["projection"], "EPSG:4326", always_xy=True)
    h = 500.0 * w["km"]
    xs, ys = back.transform([-h, h, h, -h], [-h, -h, h, h])
    return shapely.Polygon(zip(xs, ys, strict=True))


def test_training_windows_avoid_every_test_window() -> None:
    """The belief's training windows overlap neither test set, nor each other; rounds 1-7 take
    one window per stratum of 3-30 % (densest first), the later rounds one of each stratum that
    has a free window left."""
    train = load_mining_maps(selection="train")
    tests = load_mining_maps() + load_mining_maps(selection="dense")
    outlines = [_outline(m) for m in train]
    test_outlines = [_outline(t) for t in tests]
    for i, a in enumerate(outlines):
        assert all(a.intersection(t).area == 0.0 for t in test_outlines)
        assert all(a.intersection(b).area == 0.0 for b in outlines[i + 1 :])
    rounds = np.array([m.meta["round"] for m in train])
    assert rounds.tolist() == sorted(rounds.tolist()) and rounds.max() == TRAIN_ROUNDS
    covered = np.array([float(m.truth.mean()) for m in train])
    strata = np.digitize(covered, np.geomspace(0.03, 0.30, NUM_WINDOWS + 1))
    assert ((strata >= 1) & (strata <= NUM_WINDOWS)).all()
    for r in range(1, TRAIN_ROUNDS + 1):
        in_round = strata[rounds == r].tolist()
        assert in_round == sorted(set(in_round), reverse=True)  # one per stratum, densest first
        if r <= 7:
            assert in_round == list(range(NUM_WINDOWS, 0, -1))


def test_mining_count_and_bad_cache(tmp_path) -> None:
    assert len(load_maps("mining", count=2)) == 2
    with pytest.raises(ConfigError, match="has 5 maps; asked for 6"):
        load_maps("mining", count=6)
    assert len(load_maps("mining-dense", count=1)) == 1
    with pytest.raises(MapFormatError, match=r"missing or corrupt.*build_mining_preset"):
        load_mining_maps(tmp_path / "none.npz")
    with pytest.raises(ConfigError, match="selection must be one of stratified, dense, train"):
        load_mining_maps(selection="sparse")
