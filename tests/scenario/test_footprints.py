"""A polygon truth over imported imagery, and the real Zanzibar scene end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import ImportFailedError
from aoisearch.scenario import import_geotiff, import_image, load_map
from aoisearch.scenario.footprints import detector_scores, with_polygon_truth
from aoisearch.scenario.imagery import METAL_ROOF_HSV_BOX

rasterio = pytest.importorskip("rasterio")
from pyproj import Transformer  # noqa: E402
from rasterio.transform import Affine  # noqa: E402

ORTHO = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "ortho"
RED_BOX = ((200, 0, 0), (255, 80, 80))
runner = CliRunner()


def _scene(tmp_path: Path) -> tuple[Path, Path]:
    """A 40 x 60 px UTM image (1 m px) with three red 10 x 10 roofs; polygons for two of them."""
    rgb = np.full((40, 60, 3), (60, 140, 50), dtype=np.uint8)
    roofs = [(0, 0), (20, 30), (20, 50)]  # (row, col) of each roof's top-left pixel
    for r, c in roofs:
        rgb[r : r + 10, c : c + 10] = (220, 40, 30)
    tif = tmp_path / "roofs.tif"
    transform = Affine(1.0, 0, 530_000.0, 0, -1.0, 9_320_000.0)
    with rasterio.open(
        tif, "w", driver="GTiff", height=40, width=60, count=3, dtype="uint8",
        crs="EPSG:32737", transform=transform,
    ) as dst:  # fmt: skip
        dst.write(np.moveaxis(rgb, -1, 0))
    to_wgs = Transformer.from_crs("EPSG:32737", "EPSG:4326", always_xy=True)
    features = []
    for r, c in roofs[:2]:  # the third roof is not mapped: a false positive of the rule
        xs = [530_000 + c, 530_000 + c + 10, 530_000 + c + 10, 530_000 + c, 530_000 + c]
        ys = [9_320_000 - r, 9_320_000 - r, 9_320_000 - r - 10, 9_320_000 - r - 10, 9_320_000 - r]
        lon, lat = to_wgs.transform(xs, ys)
        ring = [[a, b] for a, b in zip(lon, lat, strict=True)]
        features.append({"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [ring]}})
    geojson = tmp_path / "roofs.geojson"
    geojson.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return tif, geojson


def test_polygons_become_the_truth_and_score_the_rule(tmp_path: Path) -> None:
    tif, geojson = _scene(tmp_path)
    detected = import_geotiff(tif, grid=(4, 6), rgb_box=RED_BOX)  # 10 px cells: one roof each
    aoi = with_polygon_truth(detected, geojson)
    expected = np.zeros((4, 6), dtype=np.float32)
    expected[0, 0] = expected[2, 3] = 1.0
    assert np.abs(aoi.truth - expected).max() < 0.05  # rasterised on a grid 8x finer
    assert np.array_equal(aoi.detector, detected.detector)
    scores = aoi.meta["detector"]["scores"]
    assert scores["precision"] == pytest.approx(2 / 3) and scores["recall"] == 1.0
    assert aoi.meta["truth"]["polygons"] == 2


def test_a_polygon_truth_needs_a_place(tmp_path: Path) -> None:
    from PIL import Image

    _, geojson = _scene(tmp_path)
    rgb = np.zeros((20, 20, 3), dtype=np.uint8)
    rgb[:10] = (220, 40, 30)
    Image.fromarray(rgb).save(tmp_path / "plain.png")
    plain = import_image(tmp_path / "plain.png", grid=(2, 2), rgb_box=RED_BOX)
    with pytest.raises(ImportFailedError, match="needs a georeferenced image"):
        with_polygon_truth(plain, geojson)


def test_detector_scores_count_cells_above_the_threshold() -> None:
    truth = np.array([[1.0, 1.0, 0.0, 0.0]], dtype=np.float32)
    detector = np.array([[1.0, 0.0, 1.0, 0.0]], dtype=np.float32)
    scores = detector_scores(truth, detector)
    assert scores["precision"] == 0.5 and scores["recall"] == 0.5 and scores["f1"] == 0.5


@pytest.mark.skipif(not ORTHO.is_dir(), reason="../shared/data/ortho is not here")
def test_the_zanzibar_scene_end_to_end(tmp_path: Path) -> None:
    photo = ORTHO / "zanzibar_village_oam.tif"
    low, high = METAL_ROOF_HSV_BOX
    box = f"{','.join(map(str, low))}:{','.join(map(str, high))}"
    result = runner.invoke(
        app,
        ["scenario", "import", str(photo), "--cell-m", "4", "--hsv-box", box, "--truth",
         str(ORTHO / "zanzibar_village_osm_buildings.geojson"), "--out", str(tmp_path / "z.npz")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    aoi = load_map(tmp_path / "z.npz")
    assert aoi.shape == (75, 152) and aoi.meta["crs"] == "EPSG:3857"  # 608 x 302 m on the ground
    scores = aoi.meta["detector"]["scores"]
    assert scores["precision"] > 0.7 and scores["recall"] > 0.5, scores
    assert aoi.meta["truth"]["polygons"] > 100  # 121 of the 201 lie over the photo
    result = runner.invoke(
        app, ["plan", "--maps", str(tmp_path / "z.npz"), "--method", "lawnmower", "--steps",
              "800", "--out", str(tmp_path / "z.plan"), "--picture", str(tmp_path / "z.png")],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    items = json.loads((tmp_path / "z.plan").read_text())["mission"]["items"]
    lat = np.array([i["params"][4] for i in items if i["command"] == 16])
    lon = np.array([i["params"][5] for i in items if i["command"] == 16])
    x, y = Transformer.from_crs("EPSG:4326", "EPSG:3857", always_xy=True).transform(lon, lat)
    with rasterio.open(photo) as src:
        left, bottom, right, top = src.bounds
    assert (x > left).all() and (x < right).all() and (y > bottom).all() and (y < top).all()
    assert (tmp_path / "z.png").stat().st_size > 10_000
