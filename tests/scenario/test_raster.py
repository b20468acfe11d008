"""Windowed imagery import: kernel = NumPy rule, layouts, bit depths, georeferencing, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from aoisearch.errors import ConfigError, ImportFailedError
from aoisearch.scenario import BLUE_TARP_HSV_BOX, import_geotiff, import_image
from aoisearch.scenario.imagery import rule_mask
from aoisearch.scenario.io import load_map, save_map
from aoisearch.scenario.raster import pixel_edges, windows
from aoisearch.scenario.raster_kernels import count_rule_pixels, hsv_tables
from aoisearch.scenario.types import map_georef

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import Affine  # noqa: E402

RED, BLUE, GREEN = (230, 20, 25), (20, 40, 230), (40, 160, 50)
RED_BOX = ((200, 0, 0), (255, 80, 80))


def write_tiff(path: Path, bands: np.ndarray, *, crs="EPSG:32633", transform=None, **extra):
    count, height, width = bands.shape
    profile = {
        "driver": "GTiff",
        "height": height,
        "width": width,
        "count": count,
        "dtype": bands.dtype.name,
        "crs": crs,
        "transform": transform or Affine(0.5, 0.0, 500_000.0, 0.0, -0.5, 4_000_000.0),
        **extra,
    }
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(bands)
    return path


def reference_counts(rgb, valid, row_edges, col_edges, **rule):
    mask, _ = rule_mask(rgb, **({"rgb_box": None, "hsv_box": None} | rule))
    mask &= valid
    out = np.zeros((len(row_edges) - 1, len(col_edges) - 1, 2), dtype=np.int64)
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            rows = slice(row_edges[i], row_edges[i + 1])
            cols = slice(col_edges[j], col_edges[j + 1])
            out[i, j] = mask[rows, cols].sum(), valid[rows, cols].sum()
    return out


@settings(max_examples=40, deadline=None)
@given(st.data())
def test_compiled_counts_equal_the_numpy_rule(data: st.DataObject) -> None:
    height, width = data.draw(st.integers(1, 30)), data.draw(st.integers(1, 30))
    rows, cols = data.draw(st.integers(1, height)), data.draw(st.integers(1, width))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31)))
    rgb = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    valid = rng.random((height, width)) < 0.8
    rule = data.draw(
        st.sampled_from(
            [
                {"hsv_box": BLUE_TARP_HSV_BOX},
                {"hsv_box": ((170, 30, 30), (10, 255, 255))},
                {"rgb_box": ((50, 0, 60), (255, 200, 255))},
            ]
        )
    )
    row_edges = pixel_edges(height, height / rows, rows)
    col_edges = pixel_edges(width, width / cols, cols)
    counts = np.zeros((rows, cols, 2), dtype=np.int64)
    colour_range = np.array([[255] * 3, [0] * 3], dtype=np.int64)
    kind, box = next(iter(rule.items()))
    count_rule_pixels(
        np.ascontiguousarray(np.moveaxis(rgb, -1, 0)),
        valid,
        True,
        np.repeat(np.arange(rows), np.diff(row_edges)),
        np.repeat(np.arange(cols), np.diff(col_edges)),
        kind == "hsv_box",
        np.asarray(box[0], dtype=np.int64),
        np.asarray(box[1], dtype=np.int64),
        *hsv_tables(),
        counts,
        colour_range,
    )
    assert np.array_equal(counts, reference_counts(rgb, valid, row_edges, col_edges, **rule))
    if valid.any():
        assert np.array_equal(colour_range[0], rgb[valid].min(axis=0))
        assert np.array_equal(colour_range[1], rgb[valid].max(axis=0))


def test_windows_cover_every_cell_once_within_the_budget() -> None:
    row_edges = pixel_edges(1000, 33.7, 29)
    col_edges = pixel_edges(5000, 33.7, 148)
    seen = np.zeros((29, 148), dtype=int)
    for r0, r1, c0, c1 in windows(row_edges, col_edges, budget=200_000):
        seen[r0:r1, c0:c1] += 1
        pixels = (row_edges[r1] - row_edges[r0]) * (col_edges[c1] - col_edges[c0])
        assert pixels <= 200_000 or (r1 - r0 == 1 and c1 - c0 == 1)
    assert (seen == 1).all()


def _two_colours(shape=(40, 60)) -> tuple[np.ndarray, np.ndarray]:
    mask = np.zeros(shape, dtype=bool)
    mask[:20, :30] = True
    mask[25:, 40:] = True
    rgb = np.where(mask[..., None], RED, GREEN).astype(np.uint8)
    return rgb, mask


def test_layouts_and_bit_depths_are_read_at_their_real_values(tmp_path: Path) -> None:
    rgb, mask = _two_colours()
    expected = import_image(_save(tmp_path / "rgb.png", rgb), grid=(4, 6), rgb_box=RED_BOX).truth
    assert np.allclose(expected, mask.reshape(4, 10, 6, 10).mean(axis=(1, 3)))
    # 16-bit RGB: 257 * v is v in 8 bits (a 16-bit 65535 is 255, not a clipped garbage value)
    wide = rgb.astype(np.uint16) * 257
    tif = write_tiff(tmp_path / "rgb16.tif", np.moveaxis(wide, -1, 0))
    assert np.array_equal(import_geotiff(tif, grid=(4, 6), rgb_box=RED_BOX).truth, expected)
    # palette PNG: indices expanded through the colour table
    pal = Image.fromarray(mask.astype(np.uint8), mode="P")
    pal.putpalette([*GREEN, *RED] + [0] * 762)
    got = import_image(_save(tmp_path / "pal.png", pal), grid=(4, 6), rgb_box=RED_BOX).truth
    assert np.array_equal(got, expected)
    # RGBA: transparent pixels never pass and are reported as nodata
    rgba = np.dstack([rgb, np.full(mask.shape, 255, np.uint8)])
    rgba[:10, :, 3] = 0
    aoi = import_image(_save(tmp_path / "rgba.png", rgba), grid=(4, 6), rgb_box=RED_BOX)
    assert np.array_equal(aoi.truth[1:], expected[1:]) and not aoi.truth[0].any()
    assert aoi.meta["nodata_fraction"] == pytest.approx(0.25)
    # 16-bit grey: a bright-grey rule sees the real values (value 50000 -> 195 in 8 bits)
    grey = np.where(mask, 50000, 1000).astype(np.uint16)
    aoi = import_image(
        _save(tmp_path / "g16.png", grey), grid=(4, 6), rgb_box=((190,) * 3, (200,) * 3)
    )
    assert np.array_equal(aoi.truth, expected)


def _save(path: Path, image) -> Path:
    (image if isinstance(image, Image.Image) else Image.fromarray(image)).save(path)
    return path


def test_world_file_and_prj_give_a_map_that_knows_where_it_lies(tmp_path: Path) -> None:
    from pyproj import CRS

    rgb, mask = _two_colours((40, 60))
    path = _save(tmp_path / "survey.png", rgb)
    # world file: pixel size 0.5 m, centre of the top-left pixel at (500000.25, 3999999.75)
    (tmp_path / "survey.pgw").write_text("0.5\n0\n0\n-0.5\n500000.25\n3999999.75\n")
    (tmp_path / "survey.prj").write_text(CRS.from_epsg(32633).to_wkt("WKT1_ESRI"))
    aoi = import_image(path, cell_m=5.0, rgb_box=RED_BOX)
    assert aoi.shape == (4, 6)  # 20 x 30 m on the ground in 5 m cells
    assert np.allclose(aoi.truth, mask.reshape(4, 10, 6, 10).mean(axis=(1, 3)))
    georef = map_georef(aoi.meta)
    assert georef is not None and georef.crs == "EPSG:32633"
    # cells are 5 m on the ground: 5 x 0.9996 UTM metres (the scale factor on the meridian)
    assert georef.geotransform == pytest.approx((4.998, 0.0, 500_000.0, 0.0, -4.998, 4e6), rel=1e-5)
    assert georef.cell_size_m == (5.0, 5.0)
    save_map(tmp_path / "m.npz", aoi)
    assert map_georef(load_map(tmp_path / "m.npz").meta) == georef


def test_aux_xml_georeferencing_is_read(tmp_path: Path) -> None:
    rgb, _ = _two_colours((40, 60))
    path = tmp_path / "ortho.png"
    with rasterio.open(
        path,
        "w",
        driver="PNG",
        width=60,
        height=40,
        count=3,
        dtype="uint8",
        crs="EPSG:32633",
        transform=Affine(0.5, 0, 500_000, 0, -0.5, 4_000_000),
    ) as dst:
        dst.write(np.moveaxis(rgb, -1, 0))
    assert (tmp_path / "ortho.png.aux.xml").is_file()
    aoi = import_image(path, cell_m=2.5, rgb_box=RED_BOX)
    assert aoi.shape == (8, 12) and aoi.meta["crs"] == "EPSG:32633"


def test_cell_size_is_in_ground_metres_not_web_mercator_units(tmp_path: Path) -> None:
    # at latitude 60 degrees a web-mercator unit is half a metre on the ground
    from pyproj import Transformer

    x, y = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True).transform(10.0, 60.0)
    rgb, _ = _two_colours((200, 300))
    transform = Affine(1.0, 0, x, 0, -1.0, y)
    tif = write_tiff(
        tmp_path / "merc.tif", np.moveaxis(rgb, -1, 0), crs="EPSG:3857", transform=transform
    )
    aoi = import_geotiff(tif, cell_m=5.0, rgb_box=RED_BOX)
    # about 10 CRS units = 5 ground metres per cell: web-mercator units are ground metres times
    # 1/cos(lat) on its sphere, times sqrt(1 - e² sin² lat) = 0.9975 more on the WGS84 ellipsoid
    assert aoi.shape == (20, 30)
    assert aoi.meta["geotransform"][0] == pytest.approx(10.0 * 0.99749, rel=1e-4)


def test_overviews_are_used_when_asked(tmp_path: Path) -> None:
    rgb, _ = _two_colours((400, 600))
    tif = write_tiff(
        tmp_path / "cog.tif", np.moveaxis(rgb, -1, 0), tiled=True, blockxsize=128, blockysize=128
    )
    with rasterio.open(tif, "r+") as dst:
        dst.build_overviews([2, 4], rasterio.enums.Resampling.nearest)
    full = import_geotiff(tif, cell_m=20.0, rgb_box=RED_BOX)  # 40 px cells
    fast = import_geotiff(tif, cell_m=20.0, rgb_box=RED_BOX, min_px_per_cell=10)
    assert fast.meta["overview_factor"] == 4 and "overview_factor" not in full.meta
    assert np.abs(fast.truth - full.truth).max() < 0.1  # cell edges rounded to 4 px


@pytest.mark.parametrize(
    ("setup", "kwargs", "error", "message"),
    [
        ("plain", {"cell_m": 2.0}, ImportFailedError, "has no georeferencing"),
        ("worldfile", {"cell_m": 2.0}, ImportFailedError, "no CRS, so its units are unknown"),
        ("tiff", {"cell_m": 0.1}, ImportFailedError, "smaller than a pixel"),
        ("tiff", {"cell_m": 50.0}, ImportFailedError, "larger than the image"),
        ("tiff", {"cell_m": 2.0, "grid": (2, 2)}, ConfigError, "not both"),
        ("tiff", {"cell_m": -1.0}, ConfigError, "positive number of metres"),
        ("truncated", {"grid": (4, 4)}, ImportFailedError, "truncated or corrupt"),
        ("blank", {"grid": (4, 4)}, ImportFailedError, "same colour"),
        ("float", {"grid": (4, 4)}, ImportFailedError, "needs 8-bit R, G, B"),
    ],
)
def test_bad_images_get_clear_messages(tmp_path: Path, setup, kwargs, error, message) -> None:
    rgb, _ = _two_colours((40, 60))
    path = tmp_path / "bad.png"
    if setup == "plain":
        _save(path, rgb)
    elif setup == "worldfile":
        _save(path, rgb)
        (tmp_path / "bad.pgw").write_text("0.5\n0\n0\n-0.5\n500000.25\n3999999.75\n")
    elif setup in ("tiff", "float"):
        path = tmp_path / "bad.tif"
        bands = np.moveaxis(rgb, -1, 0)
        write_tiff(path, bands.astype(np.float32) if setup == "float" else bands)
    elif setup == "truncated":
        path = tmp_path / "bad.jpg"
        big = np.random.default_rng(0).integers(0, 256, (400, 400, 3), dtype=np.uint8)
        Image.fromarray(big).save(path, quality=95)
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif setup == "blank":
        _save(path, np.full((40, 60, 3), 128, dtype=np.uint8))
    with pytest.raises(error, match=message):
        import_image(path, rgb_box=RED_BOX, **kwargs)


def _make_big_tiff(path: Path, height: int, width: int, tile: int) -> np.ndarray:
    """A tiled, compressed RGB GeoTIFF: red tiles on a checker of 1 in 7, black elsewhere.

    Only the red tiles are written (a sparse GeoTIFF: the others read as zeros), so making it
    costs a fraction of its size. Returns the (tile rows, tile cols) grid of red tiles.
    """
    rows, cols = height // tile, width // tile
    red = (np.add.outer(np.arange(rows), 3 * np.arange(cols)) % 7) == 0
    profile = {
        "driver": "GTiff",
        "height": height,
        "width": width,
        "count": 3,
        "dtype": "uint8",
        "crs": "EPSG:32633",
        "transform": Affine(0.1, 0, 500_000.0, 0, -0.1, 4_000_000.0),
        "tiled": True,
        "blockxsize": tile,
        "blockysize": tile,
        "compress": "deflate",
        "sparse_ok": True,
    }
    block = np.empty((3, tile, tile), dtype=np.uint8)
    block[:] = np.array(RED, dtype=np.uint8)[:, None, None]
    with rasterio.open(path, "w", **profile) as dst:
        for r, c in np.argwhere(red):
            dst.write(block, window=rasterio.windows.Window(c * tile, r * tile, tile, tile))
    return red


@pytest.mark.slow
def test_a_2e8_pixel_geotiff_imports_under_a_2_gib_address_space(tmp_path: Path) -> None:
    height, width, tile = 12_800, 16_384, 512  # 2.1e8 pixels, 629 MB of RGB
    red = _make_big_tiff(tmp_path / "big.tif", height, width, tile)
    from aoisearch.scenario.raster import ground_pixel_size_m, open_raster

    with open_raster(tmp_path / "big.tif") as (_, info):
        cell_m = tile * min(ground_pixel_size_m(info))  # one tile per cell
    script = f"""
import resource, sys
resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))
from aoisearch.scenario import import_geotiff, save_map
aoi = import_geotiff(sys.argv[1], cell_m={cell_m!r}, rgb_box={RED_BOX!r})
save_map(sys.argv[2], aoi)
# VmHWM is this process's own peak: ru_maxrss also counts the parent's peak RSS from before the
# exec (Linux keeps it across vfork + exec), which inside a big pytest worker is over 1 GB.
status = open("/proc/self/status").read().split("VmHWM:")
own_peak_kb = status[1].split()[0] if len(status) > 1 else None
print(own_peak_kb or resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "big.tif"), str(tmp_path / "big.npz")],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    aoi = load_map(tmp_path / "big.npz")
    assert aoi.shape == red.shape
    assert np.array_equal(aoi.truth, red.astype(np.float32))
    peak_mb = int(done.stdout.split()[-1]) / 1024
    print(f"peak RSS {peak_mb:.0f} MB for {height * width:.3g} pixels")
    assert peak_mb < 1024
    assert json.dumps(aoi.meta["geotransform"])  # the map knows where it lies


def test_bad_inputs_on_the_command_line_print_one_error_line(tmp_path: Path) -> None:
    """No traceback: each bad input is one ``error: ...`` line and exit status 2."""
    rgb, _ = _two_colours((40, 60))
    _save(tmp_path / "plain.png", rgb)
    _save(tmp_path / "blank.png", np.full((40, 60, 3), 7, dtype=np.uint8))
    noisy = np.random.default_rng(0).integers(0, 256, (300, 300, 3), dtype=np.uint8)
    _save(tmp_path / "cut.jpg", noisy)
    cut = tmp_path / "cut.jpg"
    cut.write_bytes(cut.read_bytes()[: cut.stat().st_size // 2])
    tif = write_tiff(tmp_path / "geo.tif", np.moveaxis(rgb, -1, 0))
    cases = [
        (["plain.png", "--cell-m", "2"], "has no georeferencing"),
        (["blank.png", "--grid", "4x4"], "same colour"),
        (["cut.jpg", "--grid", "4x4"], "truncated or corrupt"),
        ([str(tif), "--cell-m", "0.01"], "smaller than a pixel"),
        ([str(tif), "--cell-m", "500"], "larger than the image"),
    ]
    for args, message in cases:
        proc = subprocess.run(
            [sys.executable, "-c", "from aoisearch.cli import main; main()", "scenario", "import",
             *args, "--rgb-box", "200,0,0:255,80,80", "--out", "m.npz"],
            capture_output=True, text=True, cwd=tmp_path, timeout=120,
        )  # fmt: skip
        assert proc.returncode == 2, (args, proc.stderr[-2000:])
        assert proc.stderr.startswith("error: ") and message in proc.stderr, proc.stderr
        assert "Traceback" not in proc.stderr


def test_show_draws_a_placed_map_on_its_crs_axes(tmp_path: Path) -> None:
    from aoisearch.scenario.viewer import _ground_axes, render_map

    rgb, _ = _two_colours((40, 60))
    aoi = import_geotiff(write_tiff(tmp_path / "g.tif", np.moveaxis(rgb, -1, 0)), cell_m=5.0,
                         rgb_box=RED_BOX)  # fmt: skip
    extent, labels = _ground_axes(aoi)
    assert labels == ("easting (m, EPSG:32633)", "northing (m)")
    assert extent == pytest.approx(
        (500_000.0, 500_000.0 + 6 * 4.998, 4e6 - 4 * 4.998, 4e6), rel=1e-6
    )
    plain = import_image(_save(tmp_path / "p.png", rgb), grid=(4, 6), rgb_box=RED_BOX)
    assert _ground_axes(plain) == (None, ("column", "row"))
    assert render_map(aoi, tmp_path / "m.png").stat().st_size > 1000


def test_a_geojson_window_knows_where_it_lies() -> None:
    from aoisearch.field.map_geo import GridGeoReference
    from aoisearch.scenario import data_path, import_geojson

    lon, lat = -70.38, -12.96
    aoi = import_geojson(
        data_path("madre_de_dios_2024.geojson"), window=(lon, lat, 8.0), grid=(180, 180)
    )
    geo = GridGeoReference(map_georef(aoi.meta))
    # the window's centre is the corner shared by cells (89, 89) and (90, 90)
    centre_lat, centre_lon = geo.cell_to_latlon(89.5, 89.5)
    assert float(centre_lat) == pytest.approx(lat, abs=1e-9)
    assert float(centre_lon) == pytest.approx(lon, abs=1e-9)
    north_lat, _ = geo.cell_to_latlon(-0.5, 89.5)  # the top edge: 4 km north
    assert (float(north_lat) - lat) * 110_574 == pytest.approx(4000, rel=2e-3)
