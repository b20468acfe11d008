"""The map type and its .npz format: validation, round trips, and refusal of bad files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.scenario import AoiMap, load_map, load_maps, save_map, stack_maps


def make_map(height: int = 6, width: int = 4, seed: int = 0) -> AoiMap:
    rng = np.random.default_rng(seed)
    truth = rng.random((height, width)).astype(np.float32)
    return AoiMap(truth=truth, detector=truth[::-1].copy(), meta={"name": f"m{seed}", "seed": seed})


def write_npz(path: Path, **arrays: object) -> Path:
    np.savez(path, **arrays)
    return path


def test_properties_and_aoi_fraction() -> None:
    truth = np.zeros((3, 5), dtype=np.float32)
    truth[0, :3] = 0.9
    m = AoiMap(truth=truth, detector=truth.copy(), meta={})
    assert (m.height, m.width, m.shape) == (3, 5, (3, 5))
    assert m.aoi_fraction() == pytest.approx(3 / 15)


@pytest.mark.parametrize(
    ("truth", "detector", "message"),
    [
        (np.zeros((2, 2, 2), np.float32), np.zeros((2, 2, 2), np.float32), "2-D"),
        (np.zeros((2, 2), np.float32), np.zeros((2, 3), np.float32), "must have the same"),
        (np.zeros((2, 2), np.float64), np.zeros((2, 2), np.float32), "float32"),
        (np.full((2, 2), np.nan, np.float32), np.zeros((2, 2), np.float32), "NaN"),
        (np.full((2, 2), 1.5, np.float32), np.zeros((2, 2), np.float32), "out of range"),
        (np.zeros((2, 2), np.float32), np.full((2, 2), -0.1, np.float32), "detector"),
        ([[0.0]], np.zeros((1, 1), np.float32), "numpy array"),
    ],
)
def test_aoimap_refuses_bad_grids(truth: object, detector: object, message: str) -> None:
    with pytest.raises(MapFormatError, match=message):
        AoiMap(truth=truth, detector=detector, meta={})  # type: ignore[arg-type]


def test_aoimap_refuses_meta_that_is_not_json() -> None:
    grid = np.zeros((2, 2), np.float32)
    with pytest.raises(MapFormatError, match="JSON"):
        AoiMap(truth=grid, detector=grid, meta={"bad": object()})


def test_round_trip_is_exact_and_atomic(tmp_path: Path) -> None:
    m = make_map()
    path = tmp_path / "sub" / "map.npz"
    save_map(path, m)
    back = load_map(path)
    assert np.array_equal(back.truth, m.truth) and back.truth.dtype == np.float32
    assert np.array_equal(back.detector, m.detector)
    assert back.meta == m.meta
    assert sorted(p.name for p in path.parent.iterdir()) == ["map.npz"]  # no temp file left


def test_save_refuses_other_suffix(tmp_path: Path) -> None:
    with pytest.raises(MapFormatError, match=r"\.npz"):
        save_map(tmp_path / "map.npy", make_map())


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(MapFormatError, match="does not exist"):
        load_map(tmp_path / "nope.npz")


def test_load_not_an_npz(tmp_path: Path) -> None:
    path = tmp_path / "text.npz"
    path.write_text("hello")
    with pytest.raises(MapFormatError, match=r"is a text file \(it starts with b'hello'\), not an"):
        load_map(path)


def test_load_single_array_file(tmp_path: Path) -> None:
    path = tmp_path / "array.npz"
    with path.open("wb") as handle:
        np.save(handle, np.zeros((2, 2), np.float32))
    with pytest.raises(MapFormatError, match=r"is a single \.npy array, not an \.npz"):
        load_map(path)


def test_load_missing_keys(tmp_path: Path) -> None:
    path = write_npz(tmp_path / "m.npz", truth=np.zeros((2, 2), np.float32))
    with pytest.raises(MapFormatError, match="lacks key\\(s\\) detector, meta"):
        load_map(path)


def _valid_arrays() -> dict[str, np.ndarray]:
    grid = np.zeros((3, 3), np.float32)
    return {"truth": grid, "detector": grid.copy(), "meta": np.array(json.dumps({"name": "x"}))}


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("truth", np.array([[0.1, np.nan], [0.2, 0.3]], np.float32), "truth holds 1 NaN"),
        ("detector", np.full((3, 3), 2.0, np.float32), "detector holds values out of range"),
        ("truth", np.full((3, 3), -1.0, np.float32), "out of range"),
        ("truth", np.zeros((3, 3), np.float64), "float32"),
        ("truth", np.zeros((3,), np.float32), "2-D"),
        ("detector", np.zeros((3, 4), np.float32), "shape"),
        ("meta", np.array("{not json"), "not valid JSON"),
        ("meta", np.array("[1, 2]"), "JSON object"),
        ("meta", np.zeros(3), "JSON string"),
    ],
)
def test_load_refuses_bad_content(
    tmp_path: Path, key: str, value: np.ndarray, message: str
) -> None:
    arrays = _valid_arrays()
    arrays[key] = value
    path = write_npz(tmp_path / "bad.npz", **arrays)
    with pytest.raises(MapFormatError, match=message) as info:
        load_map(path)
    assert "bad.npz" in str(info.value)  # the message names the file


def test_load_maps_from_folder_file_and_preset(tmp_path: Path) -> None:
    for i in (2, 0, 1):
        save_map(tmp_path / f"map_{i:03d}.npz", make_map(seed=i))
    maps = load_maps(tmp_path)
    assert [m.meta["seed"] for m in maps] == [0, 1, 2]  # sorted by name
    assert len(load_maps(tmp_path, count=2)) == 2
    assert load_maps(tmp_path / "map_001.npz")[0].meta["seed"] == 1
    generated = load_maps("sparse", count=2, seed=3)
    assert len(generated) == 2 and generated[0].meta["base_seed"] == 3
    with pytest.raises(ConfigError, match="only 3"):
        load_maps(tmp_path, count=4)


def test_load_maps_refuses_unknown_source_and_empty_folder(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="presets: paper, uniform, clustered, sparse"):
        load_maps("no-such-preset")
    with pytest.raises(MapFormatError, match=r"no \.npz"):
        load_maps(tmp_path)
    with pytest.raises(MapFormatError, match="does not exist"):
        load_maps(tmp_path / "missing.npz")


def test_stack_maps() -> None:
    truth, detector = stack_maps([make_map(seed=0), make_map(seed=1)])
    assert truth.shape == detector.shape == (2, 6, 4) and truth.dtype == np.float32
    with pytest.raises(MapFormatError, match="different shapes"):
        stack_maps([make_map(), make_map(height=5)])
    with pytest.raises(MapFormatError, match="empty"):
        stack_maps([])
