"""GeoJSON and GeoTIFF importers, checked against independent geodesic areas and made rasters."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario import BLUE_TARP_HSV_BOX, data_path, import_geojson, import_geotiff

shapely = pytest.importorskip("shapely")
pyproj = pytest.importorskip("pyproj")
rasterio = pytest.importorskip("rasterio")
from shapely.geometry import shape  # noqa: E402

GEOJSON = data_path("madre_de_dios_2024.geojson")
# Centre of the densest mining window (see test_mining.py); 6 km keeps it partly covered.
HAND_WINDOW = (-70.38104, -12.95894, 6.0)


def geodesic_covered_km2(path: Path, window: tuple[float, float, float]) -> float:
    """Mined area inside the window, measured on the ellipsoid in lon/lat (no projected grid)."""
    lon, lat, km = window
    # The window's outline: a square in the window's own aeqd projection, densified and taken
    # back to lon/lat; from there on everything happens in lon/lat with geodesic areas.
    half = 500.0 * km
    side = np.linspace(-half, half, 201)
    xs = np.concatenate([side, np.full(201, half), side[::-1], np.full(201, -half)])
    ys = np.concatenate([np.full(201, -half), side, np.full(201, half), side[::-1]])
    to_lonlat = pyproj.Transformer.from_crs(
        f"+proj=aeqd +lat_0={lat} +lon_0={lon} +datum=WGS84 +units=m", "EPSG:4326", always_xy=True
    )
    outline = shapely.Polygon(np.column_stack(to_lonlat.transform(xs, ys)))
    features = json.loads(path.read_text())["features"]
    covered = shapely.union_all([shape(f["geometry"]) for f in features]).intersection(outline)
    area_m2, _ = pyproj.Geod(ellps="WGS84").geometry_area_perimeter(covered)
    return abs(area_m2) / 1e6


def test_geojson_window_matches_independent_geodesic_area() -> None:
    aoi_map = import_geojson(GEOJSON, window=HAND_WINDOW, grid=(120, 120), supersample=8)
    cell_km2 = (HAND_WINDOW[2] / 120) ** 2
    imported = float(aoi_map.truth.astype(np.float64).sum()) * cell_km2
    expected = geodesic_covered_km2(GEOJSON, HAND_WINDOW)
    print(f"window {HAND_WINDOW}: imported {imported:.3f} km2, geodesic {expected:.3f} km2")
    assert 5.0 < expected < 30.0  # a partly mined window, not an empty or a full one
    assert imported == pytest.approx(expected, rel=0.01)
    assert np.array_equal(aoi_map.detector, aoi_map.truth)
    assert aoi_map.meta["window"] == {"lon": -70.38104, "lat": -12.95894, "km": 6.0}
    assert aoi_map.meta["source"] == "geojson" and aoi_map.meta["grid"] == [120, 120]


def test_geojson_orientation_north_up_west_left(tmp_path: Path) -> None:
    # One square polygon filling the north-west quarter of a 2 km window at (10 E, 0 N).
    d = 1000.0 / 111_320.0  # one km in degrees at the equator (both axes, to first order)
    square = [[10 - d, 0.0], [10.0, 0.0], [10.0, d], [10 - d, d], [10 - d, 0.0]]
    path = tmp_path / "square.geojson"
    path.write_text(json.dumps({"type": "Polygon", "coordinates": [square]}))
    truth = import_geojson(path, window=(10.0, 0.0, 2.0), grid=(10, 10)).truth
    assert truth[:5, :5].mean() > 0.97 and truth[5:, :].max() < 0.05 and truth[:, 5:].max() < 0.05


def test_geojson_empty_window_inside_the_bounds_warns() -> None:
    with pytest.warns(UserWarning, match="no polygon"):
        aoi_map = import_geojson(GEOJSON, window=(-70.9, -12.45, 2.0), grid=(20, 20))
    assert not aoi_map.truth.any()


def test_geojson_window_outside_the_data_is_refused() -> None:
    with pytest.raises(ImportFailedError, match=r"outside the data's bounds lon -70\.9268"):
        import_geojson(GEOJSON, window=(-60.0, -5.0, 8.0))


@pytest.mark.parametrize(
    ("window", "message"),
    [((-70.0, -12.0, 0.0), "window.km"), ((-70.0, -95.0, 8.0), "window.lat"), ((1, 2), "LON")],
)
def test_geojson_bad_window(window: tuple, message: str) -> None:
    with pytest.raises(ConfigError, match=message.replace("LON", r"\(lon, lat, km\)")):
        import_geojson(GEOJSON, window=window)


def test_geojson_bad_files(tmp_path: Path) -> None:
    with pytest.raises(ImportFailedError, match="does not exist"):
        import_geojson(tmp_path / "none.geojson", window=HAND_WINDOW)
    broken = tmp_path / "broken.geojson"
    broken.write_text("{ not json")
    with pytest.raises(ImportFailedError, match="not valid GeoJSON"):
        import_geojson(broken, window=HAND_WINDOW)
    points = tmp_path / "points.geojson"
    points.write_text(json.dumps({"type": "Point", "coordinates": [0, 0]}))
    with pytest.raises(ImportFailedError, match="no Polygon"):
        import_geojson(points, window=(0, 0, 1))


def write_tiff(path: Path, bands: np.ndarray, nodata: float | None = None) -> Path:
    count, height, width = bands.shape
    profile = {
        "driver": "GTiff",
        "height": height,
        "width": width,
        "count": count,
        "dtype": bands.dtype.name,
        "crs": "EPSG:32719",
        "transform": rasterio.transform.Affine(10.0, 0.0, 300_000.0, 0.0, -10.0, 8_600_000.0),
        "nodata": nodata,
    }
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(bands)
    return path


def test_geotiff_probability_band_gives_cell_means(tmp_path: Path) -> None:
    values = np.random.default_rng(0).random((1, 23, 31)).astype(np.float32)
    aoi_map = import_geotiff(write_tiff(tmp_path / "p.tif", values), grid=(4, 6))
    rows = np.array_split(np.arange(23), 4)
    cols = np.array_split(np.arange(31), 6)
    expected = np.array([[values[0][np.ix_(r, c)].mean() for c in cols] for r in rows])
    assert np.allclose(aoi_map.truth, expected, atol=1e-6)
    assert (
        aoi_map.meta["crs"] == "EPSG:32719" and aoi_map.meta["rule"]["kind"] == "probability_band"
    )


def test_geotiff_rgb_goes_through_the_rule(tmp_path: Path) -> None:
    rgb = np.zeros((3, 20, 20), dtype=np.uint8)
    rgb[:, :10, :10] = np.array([20, 40, 230], dtype=np.uint8)[:, None, None]  # blue quarter
    aoi_map = import_geotiff(
        write_tiff(tmp_path / "rgb.tif", rgb), grid=(2, 2), hsv_box=BLUE_TARP_HSV_BOX
    )
    assert aoi_map.truth.tolist() == [[1.0, 0.0], [0.0, 0.0]]


def test_geotiff_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ImportFailedError, match="does not exist"):
        import_geotiff(tmp_path / "none.tif", grid=(2, 2))
    fake = tmp_path / "fake.tif"
    fake.write_text("not a raster")
    with pytest.raises(ImportFailedError, match="not a readable GeoTIFF"):
        import_geotiff(fake, grid=(2, 2))
    big = write_tiff(tmp_path / "big.tif", np.full((1, 8, 8), 3.0, dtype=np.float32))
    with pytest.raises(ImportFailedError, match=r"values 3\.\.3; a probability band must lie in"):
        import_geotiff(big, grid=(2, 2))
    with pytest.raises(ImportFailedError, match="smaller than the 16 x 16 grid"):
        import_geotiff(
            write_tiff(tmp_path / "s.tif", np.zeros((1, 8, 8), np.float32)), grid=(16, 16)
        )
    three = write_tiff(tmp_path / "three.tif", np.zeros((3, 8, 8), dtype=np.uint8))
    with pytest.raises(ConfigError, match="has 3 bands"):
        import_geotiff(three, grid=(2, 2))
    with pytest.raises(ImportFailedError, match="needs 8-bit R, G, B"):
        import_geotiff(big, grid=(2, 2), hsv_box=BLUE_TARP_HSV_BOX)


def test_geotiff_nodata_counts_as_zero_with_a_warning(tmp_path: Path) -> None:
    values = np.full((1, 4, 4), 0.5, dtype=np.float32)
    values[0, 0, 0] = -9999.0
    path = write_tiff(tmp_path / "nd.tif", values, nodata=-9999.0)
    with pytest.warns(UserWarning, match="1 nodata"):
        aoi_map = import_geotiff(path, grid=(2, 2))
    assert aoi_map.truth[0, 0] == pytest.approx(0.375) and aoi_map.truth[1, 1] == 0.5
