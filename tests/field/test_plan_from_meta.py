"""Plans from maps that know where they lie, full-budget defaults, pilot-facing checks."""

from __future__ import annotations

import json
import re
import stat
from pathlib import Path

import numpy as np
import pytest
from pyproj import Transformer
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import ConfigError
from aoisearch.field.flightplan import MISSION_ITEMS_LIMIT, FlightPlan, waypoint_warning
from aoisearch.scenario import save_map
from aoisearch.scenario.types import AoiMap

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import Affine  # noqa: E402

runner = CliRunner()
TRANSFORM = Affine(0.25, 0.0, 530_000.0, 0.0, -0.25, 9_320_000.0)  # UTM 37S, 0.25 m pixels


def _survey_tiff(path: Path, height: int = 480, width: int = 1600) -> Path:
    """A strip of red roofs on grass, georeferenced in UTM zone 37S (near Zanzibar)."""
    rng = np.random.default_rng(0)
    roofs = np.kron(rng.random((height // 16, width // 16)) < 0.1, np.ones((16, 16), bool))
    rgb = np.where(roofs[..., None], (220, 40, 30), (60, 140, 50)).astype(np.uint8)
    profile = {
        "driver": "GTiff",
        "height": height,
        "width": width,
        "count": 3,
        "dtype": "uint8",
        "crs": "EPSG:32737",
        "transform": TRANSFORM,
    }
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(np.moveaxis(rgb, -1, 0))
    return path


def _waypoints(plan_path: Path) -> np.ndarray:
    items = json.loads(plan_path.read_text())["mission"]["items"]
    return np.array([it["params"][4:6] for it in items if it["command"] in (16, 22)])


def test_import_at_cell_m_then_plan_without_origin_stays_on_the_image(tmp_path: Path) -> None:
    tif = _survey_tiff(tmp_path / "strip.tif")
    result = runner.invoke(
        app,
        ["scenario", "import", str(tif), "--out", str(tmp_path / "strip.npz"),
         "--cell-m", "2.5", "--rgb-box", "200,0,0:255,80,80"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "48 x 160 cells" in result.output
    assert "2.5 x 2.5 m cells, CRS EPSG:32737" in result.output
    plan = tmp_path / "strip.plan"
    result = runner.invoke(
        app, ["plan", "--maps", str(tmp_path / "strip.npz"), "--method", "lawnmower",
              "--out", str(plan)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    latlon = _waypoints(plan)
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32737", always_xy=True)
    x, y = to_utm.transform(latlon[:, 1], latlon[:, 0])
    west, north = TRANSFORM.c, TRANSFORM.f
    east, south = west + 0.25 * 1600, north - 0.25 * 480
    assert (x > west).all() and (x < east).all() and (y > south).all() and (y < north).all()
    # the lawnmower's corners are the centres of the allowed area's corner cells (s = 2): the
    # geotransform of the 2.5 m grid, give or take the 0.9996 UTM scale and half a pixel
    cell = 2.5 * 0.9996
    assert x.min() == pytest.approx(west + 2.5 * cell, abs=0.3)
    assert y.max() == pytest.approx(north - 2.5 * cell, abs=0.3)
    assert x.max() == pytest.approx(west + 157.5 * cell, abs=0.3)
    assert "imaged area 1.000" in result.output
    assert stat.S_IMODE(plan.stat().st_mode) & 0o044 == 0o044  # others can read it


def test_maps_without_a_place_are_refused_clearly(tmp_path: Path) -> None:
    truth = np.zeros((30, 30), dtype=np.float32)
    save_map(tmp_path / "m.npz", AoiMap(truth=truth, detector=truth.copy()))
    base = ["plan", "--maps", str(tmp_path / "m.npz"), "--method", "lawnmower"]
    result = runner.invoke(app, [*base, "--out", str(tmp_path / "a.plan")])
    assert isinstance(result.exception, ConfigError)
    assert "does not know where it lies" in str(result.exception)
    result = runner.invoke(app, [*base, "--out", "a.plan", "--origin", "-6.1,39.2"])
    assert isinstance(result.exception, ConfigError)
    assert "--cell-m is required" in str(result.exception)
    fly = ["fly", "--connect", "udpin:127.0.0.1:1", "--method", "lawnmower"]
    result = runner.invoke(app, [*fly, "--maps", str(tmp_path / "m.npz")])
    assert isinstance(result.exception, ConfigError)
    assert "does not know where it lies" in str(result.exception)


def test_lawnmower_plan_without_steps_images_the_whole_180_map(tmp_path: Path) -> None:
    truth = np.zeros((180, 180), dtype=np.float32)
    truth[40:60, 100:130] = 1.0
    save_map(tmp_path / "m.npz", AoiMap(truth=truth, detector=truth.copy()))
    plan = tmp_path / "m.plan"
    result = runner.invoke(
        app, ["plan", "--maps", str(tmp_path / "m.npz"), "--method", "lawnmower", "--origin",
              "-6.1,39.2", "--cell-m", "2", "--out", str(plan)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    assert "18000 steps" in result.output and "imaged area 1.000" in result.output
    flown = int(re.search(r"\((\d+) before it hovers for good\)", result.output).group(1))
    assert 6475 <= flown <= 6475 + 2 * 180  # BRIEF: 6,475 + the approach
    # 36 passes, two waypoints each (collinear ones merged), plus take-off and RTL
    assert len(_waypoints(plan)) <= 2 * 36 + 4
    minutes = float(re.search(r"([\d.]+) min at 5 m/s", result.output).group(1))
    assert minutes == pytest.approx(flown * 2 / 5 / 60, rel=0.05)


def test_waypoint_warning_names_its_figure() -> None:
    far = [(-6.0 + 1e-5 * i, 39.0 + 1e-5 * (i % 2)) for i in range(MISSION_ITEMS_LIMIT)]
    plan = FlightPlan(home=(-6.0, 39.0), waypoints=far, altitude_m=10.0)
    warning = waypoint_warning(plan)
    assert warning is not None and "702 mission items" in warning and "700" in warning
    assert (
        waypoint_warning(FlightPlan(home=(-6.0, 39.0), waypoints=far[:10], altitude_m=10)) is None
    )


def test_flight_time_is_length_over_speed() -> None:
    # 0.001 degrees of latitude north and back: 2 x 110.6 m on the WGS84 ellipsoid at 6 S
    plan = FlightPlan(home=(-6.0, 39.0), waypoints=[(-5.999, 39.0)], altitude_m=10.0)
    assert plan.length_m() == pytest.approx(2 * 110.6, rel=1e-3)
    assert plan.flight_time_s(4.0) == pytest.approx((plan.length_m() + 20.0) / 4.0)


def test_zone_fences_lie_on_the_zone_cells_edges_in_the_maps_crs(tmp_path: Path) -> None:
    """Exclusion polygons of a UTM map, back in UTM: the zone's cell edges grown by 0.2 cell."""
    height, width, cell = 40, 60, 2.5
    west, north = 530_000.0, 9_320_000.0
    truth = np.zeros((height, width), dtype=np.float32)
    truth[5:35, 35:55] = 1.0
    nofly = np.zeros((height, width), dtype=bool)
    nofly[10:15, 20:30] = True
    meta = {
        "name": "utm",
        "crs": "EPSG:32737",
        "geotransform": [cell, 0.0, west, 0.0, -cell, north],
        "cell_size_m": [cell, cell],
    }
    save_map(tmp_path / "utm.npz", AoiMap(truth, truth.copy(), meta, nofly=nofly))
    plan = tmp_path / "utm.plan"
    result = runner.invoke(
        app, ["plan", "--maps", str(tmp_path / "utm.npz"), "--method", "greedy", "--steps", "200",
              "--start", "20,5", "--out", str(plan)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    fence = json.loads(plan.read_text())["geoFence"]["polygons"]
    exclusion = [p["polygon"] for p in fence if not p["inclusion"]]
    assert len(exclusion) == 1 and len(exclusion[0]) == 4
    to_utm = Transformer.from_crs("EPSG:4326", "EPSG:32737", always_xy=True)
    lat, lon = np.array(exclusion[0]).T
    x, y = to_utm.transform(lon, lat)
    pad = 0.2 * cell  # cell (r, c) spans x west + c*cell .. west + (c+1)*cell (rasterio's edges)
    assert sorted({round(v, 3) for v in x}) == [west + 20 * cell - pad, west + 30 * cell + pad]
    assert sorted({round(v, 3) for v in y}) == [north - 15 * cell - pad, north - 10 * cell + pad]
