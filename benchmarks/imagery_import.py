"""Pixels per second and peak memory of the windowed imagery import, on tiled GeoTIFFs of any size.

Builds tiled, JPEG-compressed RGB GeoTIFFs of the requested sizes (every tile a photo texture:
the real orthomosaic's first tile when ``../shared/data/ortho`` is there, else noise), then imports
each with an HSV rule at ``--cell-m`` in a fresh process (so its peak RSS is its own), after a
warm-up import so Numba compilation is not counted. Prints one line per size and writes
``benchmarks/results/imagery_import.json`` stamped with the git revision.

Run: ``.venv/bin/python benchmarks/imagery_import.py [--pixels 1e8,1e9] [--dir /tmp/x]``
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rasterio
from rasterio.transform import Affine

from _common import revision, write_json

TILE = 512
ORTHO = Path(__file__).resolve().parents[1] / "../shared/data/ortho/zanzibar_village_oam.tif"
CHILD = """
import json, resource, sys, time
from aoisearch.scenario import import_geotiff
start = time.perf_counter()
aoi = import_geotiff(sys.argv[1], cell_m=float(sys.argv[2]), hsv_box=((0, 0, 170), (179, 40, 255)))
seconds = time.perf_counter() - start
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"seconds": seconds, "peak_rss_mb": peak, "shape": list(aoi.shape)}))
"""


def texture() -> np.ndarray:
    """A (3, TILE, TILE) uint8 tile of photo texture."""
    if ORTHO.is_file():
        with rasterio.open(ORTHO) as src:
            return src.read((1, 2, 3), window=rasterio.windows.Window(2048, 1024, TILE, TILE))
    return np.random.default_rng(0).integers(0, 256, (3, TILE, TILE), dtype=np.uint8)


def build(path: Path, pixels: float, tile: np.ndarray) -> tuple[int, int]:
    """A square-ish tiled JPEG GeoTIFF of about ``pixels`` pixels (whole tiles, 0.1 m/px, UTM)."""
    rows = max(1, round((pixels / 2) ** 0.5 / TILE))
    cols = max(1, round(pixels / (rows * TILE * TILE)))
    profile = {
        "driver": "GTiff",
        "height": rows * TILE,
        "width": cols * TILE,
        "count": 3,
        "dtype": "uint8",
        "crs": "EPSG:32737",
        "transform": Affine(0.1, 0, 500_000.0, 0, -0.1, 9_300_000.0),
        "tiled": True,
        "blockxsize": TILE,
        "blockysize": TILE,
        "compress": "jpeg",
        "photometric": "ycbcr",
    }
    with rasterio.open(path, "w", **profile) as dst:
        for r in range(rows):
            for c in range(cols):
                dst.write(tile, window=rasterio.windows.Window(c * TILE, r * TILE, TILE, TILE))
    return rows * TILE, cols * TILE


def import_in_child(path: Path, cell_m: float) -> dict:
    """Import ``path`` in a fresh interpreter; its time and peak RSS."""
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(path), str(cell_m)],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pixels", default="2.5e7,1e8", help="comma-separated image sizes")
    parser.add_argument("--cell-m", type=float, default=2.5, help="cell side on the ground (m)")
    parser.add_argument("--dir", type=Path, default=None, help="where to build the images")
    args = parser.parse_args()
    sizes = [float(p) for p in args.pixels.split(",")]
    tile = texture()
    rows = []
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        warm = Path(folder) / "warm.tif"
        build(warm, TILE * TILE, tile)
        import_in_child(warm, args.cell_m)  # compiles (and caches) the kernels
        for size in sizes:
            path = Path(folder) / f"img_{size:.0e}.tif"
            start = time.perf_counter()
            height, width = build(path, size, tile)
            built = time.perf_counter() - start
            result = import_in_child(path, args.cell_m)
            pixels = height * width
            row = {
                "pixels": pixels,
                "height": height,
                "width": width,
                "file_mb": path.stat().st_size / 2**20,
                "build_s": built,
                "import_s": result["seconds"],
                "pixels_per_s": pixels / result["seconds"],
                "s_per_1e8_pixels": result["seconds"] * 1e8 / pixels,
                "peak_rss_mb": result["peak_rss_mb"],
                "map_shape": result["shape"],
            }
            rows.append(row)
            print(
                f"{pixels:.3g} px ({height} x {width}, {row['file_mb']:.0f} MB JPEG-tiled): "
                f"{row['pixels_per_s'] / 1e6:.1f} Mpx/s, {row['s_per_1e8_pixels']:.2f} s per 1e8 "
                f"px, peak RSS {row['peak_rss_mb']:.0f} MB, map {result['shape']}",
                flush=True,
            )
            path.unlink()
    write_json(
        Path(__file__).parent / "results" / "imagery_import.json",
        {
            "benchmark": "imagery_import",
            "revision": revision(),
            "machine": platform.platform(),
            "cell_m": args.cell_m,
            "rule": "hsv_box (0,0,170)-(179,40,255)",
            "results": rows,
        },
    )


if __name__ == "__main__":
    main()
