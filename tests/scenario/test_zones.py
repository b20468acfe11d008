"""No-fly zones of maps: the .npz layer, the generator's zones, GeoJSON import, the picture."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aoisearch.errors import ImportFailedError, MapFormatError
from aoisearch.scenario import AoiMap, generate_map, get_preset, load_maps
from aoisearch.scenario.io import load_map, save_map
from aoisearch.scenario.viewer import render_map
from aoisearch.scenario.zones import fill_pockets, import_nofly_geojson


def _map(nofly=None) -> AoiMap:
    truth = np.linspace(0, 1, 64, dtype=np.float32).reshape(8, 8)
    return AoiMap(truth, truth.copy(), {"name": "t"}, nofly=nofly)


def test_the_nofly_layer_round_trips_and_old_files_load_all_flyable(tmp_path: Path) -> None:
    nofly = np.zeros((8, 8), dtype=bool)
    nofly[2:4, 5:7] = True
    save_map(tmp_path / "zoned.npz", _map(nofly))
    np.testing.assert_array_equal(load_map(tmp_path / "zoned.npz").nofly, nofly)
    save_map(tmp_path / "open.npz", _map())
    with np.load(tmp_path / "open.npz") as archive:  # a map without zones keeps the old keys
        assert sorted(archive.files) == ["detector", "meta", "truth"]
    assert load_map(tmp_path / "open.npz").nofly is None


def test_bad_nofly_layers_are_refused() -> None:
    with pytest.raises(MapFormatError, match="bool"):
        _map(np.zeros((8, 8), dtype=np.float32))
    with pytest.raises(MapFormatError, match="shape"):
        _map(np.zeros((8, 7), dtype=bool))


def test_generator_zones_leave_maps_without_them_unchanged() -> None:
    paper, nofly = get_preset("paper"), get_preset("nofly")
    plain, zoned = generate_map(paper, 5), generate_map(nofly, 5)
    np.testing.assert_array_equal(plain.truth, zoned.truth)
    np.testing.assert_array_equal(plain.detector, zoned.detector)
    assert plain.nofly is None and zoned.nofly is not None
    assert 0.03 < zoned.nofly.mean() < 0.3
    assert not zoned.nofly[:55, :55].any()  # the start square stays clear (scale 0.9: 50 cells)
    np.testing.assert_array_equal(generate_map(nofly, 5).nofly, zoned.nofly)  # reproducible
    assert len(load_maps("nofly", count=3)) == 3


def test_pockets_cut_off_by_zones_are_filled() -> None:
    nofly = np.zeros((7, 7), dtype=bool)
    nofly[2:5, 2] = nofly[2:5, 4] = nofly[2, 2:5] = nofly[4, 2:5] = True  # a ring around (3, 3)
    filled = fill_pockets(nofly)
    assert filled[3, 3] and filled.sum() == nofly.sum() + 1


def _square_geojson(path: Path, lon0: float, lat0: float, side: float) -> Path:
    ring = [[lon0, lat0], [lon0 + side, lat0], [lon0 + side, lat0 + side], [lon0, lat0 + side]]
    geometry = {"type": "Polygon", "coordinates": [[*ring, ring[0]]]}
    path.write_text(json.dumps({"type": "Feature", "geometry": geometry, "properties": {}}))
    return path


def test_geojson_zones_close_the_cells_they_touch(tmp_path: Path) -> None:
    base = AoiMap(
        np.zeros((10, 10), np.float32),
        np.zeros((10, 10), np.float32),
        {"name": "w", "window": {"lon": 10.0, "lat": 0.0, "km": 2.0}},
    )
    # the north-east quarter of a 2 km window centred on (10, 0): about 0.009 degrees a side
    zone = _square_geojson(tmp_path / "zone.geojson", 10.0005, 0.0005, 0.008)
    zoned = import_nofly_geojson(base, zone)
    rows, cols = np.nonzero(zoned.nofly)
    assert rows.max() <= 5 and cols.min() >= 4  # north is row 0, east is the last column
    assert zoned.nofly[1:4, 6:9].all() and not zoned.nofly[7:, :3].any()
    assert zoned.meta["nofly"]["source"] == "geojson:zone.geojson"
    far = _square_geojson(tmp_path / "far.geojson", 30.0, 5.0, 0.01)
    with pytest.raises(ImportFailedError, match="outside the map"):
        import_nofly_geojson(base, far)
    with pytest.raises(ImportFailedError, match="geo-referenced"):
        import_nofly_geojson(_map(), zone)


def test_show_draws_the_zones(tmp_path: Path) -> None:
    nofly = np.zeros((8, 8), dtype=bool)
    nofly[1:5, 1:5] = True
    plain = render_map(_map(), tmp_path / "plain.png").read_bytes()
    zoned = render_map(_map(nofly), tmp_path / "zoned.png").read_bytes()
    assert plain != zoned


def test_geojson_zones_covering_the_map_or_outside_it_are_refused(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from aoisearch.cli import app

    base = AoiMap(
        np.zeros((10, 10), np.float32),
        np.zeros((10, 10), np.float32),
        {"name": "w", "window": {"lon": 10.0, "lat": 0.0, "km": 2.0}},
    )
    everything = _square_geojson(tmp_path / "all.geojson", 9.98, -0.02, 0.04)
    with pytest.raises(MapFormatError, match=r"cover 100.0 % of the map"):
        import_nofly_geojson(base, everything)
    half = _square_geojson(tmp_path / "half.geojson", 9.98, -0.02, 0.02)  # partly outside
    zoned = import_nofly_geojson(base, half)
    assert zoned.nofly is not None and 0.2 < zoned.nofly.mean() < 0.5  # clipped to the map
    # the command line says which polygon lies outside, and writes nothing
    source = tmp_path / "aoi.geojson"
    _square_geojson(source, 10.0, 0.0, 0.001)
    far = _square_geojson(tmp_path / "far.geojson", 30.0, 5.0, 0.01)
    out = tmp_path / "m.npz"
    result = CliRunner().invoke(
        app,
        ["scenario", "import", str(source), "--out", str(out), "--grid", "10x10", "--window",
         "10,0,2", "--nofly", str(far)],
    )  # fmt: skip
    assert isinstance(result.exception, ImportFailedError), result.output
    assert "polygon 0" in str(result.exception) and "outside the map" in str(result.exception)
    assert not out.exists()
