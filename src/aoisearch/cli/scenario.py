"""``aoisearch scenario ...``: generate, import, show and list AoI maps.

Bad values raise our own errors (``ConfigError``, ``ImportFailedError``, ``MapFormatError``); the
root ``main()`` prints them as ``error: ...`` and exits with status 2.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated

import typer

from aoisearch.errors import ConfigError

app = typer.Typer(
    help="Generate synthetic AoI maps, import real imagery into maps, and draw maps as PNG.",
    no_args_is_help=True,
)

_GRID_RE = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")
_INT_RE = re.compile(r"^\s*\d+\s*$")


def parse_grid(text: str) -> tuple[int, int]:
    """Parse ``ROWSxCOLS`` (e.g. ``180x180``) into two positive integers."""
    match = _GRID_RE.match(text)
    if not match:
        raise ConfigError(f"--grid must look like ROWSxCOLS, e.g. 180x180; got {text!r}")
    rows, cols = int(match.group(1)), int(match.group(2))
    if rows < 1 or cols < 1:
        raise ConfigError(f"--grid needs positive rows and cols, got {text!r}")
    return (rows, cols)


def parse_box(text: str, option: str) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
    """Parse ``A,B,C:A,B,C`` (low:high, three integers each) for ``--rgb-box``/``--hsv-box``."""
    kind = "R,G,B" if option == "--rgb-box" else "H,S,V"
    parts = text.split(":")
    triples = [p.split(",") for p in parts]
    if len(parts) != 2 or any(len(t) != 3 for t in triples):
        raise ConfigError(
            f"{option} must look like {kind}:{kind} (low:high, three integers each), got {text!r}"
        )
    if not all(_INT_RE.match(v) for t in triples for v in t):
        raise ConfigError(f"{option} values must be non-negative integers, got {text!r}")
    low, high = (tuple(int(v) for v in t) for t in triples)
    from aoisearch.scenario.imagery import check_box

    return check_box((low, high), "rgb" if option == "--rgb-box" else "hsv")


def parse_window(text: str) -> tuple[float, float, float]:
    """Parse ``LON,LAT,KM`` (window centre in degrees, side in km)."""
    from aoisearch.scenario.geo import check_window

    values = text.split(",")
    try:
        if len(values) != 3:
            raise ValueError
        numbers = tuple(float(v) for v in values)
    except ValueError:
        raise ConfigError(
            f"--window must look like LON,LAT,KM (e.g. -70.38,-12.96,8), got {text!r}"
        ) from None
    return check_window(numbers)


@app.command()
def generate(
    out: Annotated[
        Path, typer.Option("--out", help="Folder to write map_000.npz, map_001.npz, ...")
    ],
    preset: Annotated[
        str, typer.Option("--preset", help="Preset name (see `aoisearch scenario presets`).")
    ] = "paper",
    count: Annotated[
        int | None,
        typer.Option("--count", help="Number of maps [default: 20; 5, all of them, for mining]."),
    ] = None,
    seed: Annotated[
        int,
        typer.Option(
            "--seed", help="Base seed; map i uses a seed derived from (seed, i) (mining: unused)."
        ),
    ] = 0,
) -> None:
    """Write a set of maps from a preset: generated from a seed, or the real-data mining windows."""
    from tqdm import tqdm

    from aoisearch.fileio import check_out_dir
    from aoisearch.scenario.generator import generate_map, map_seed
    from aoisearch.scenario.io import save_map
    from aoisearch.scenario.presets import REAL_PRESETS, default_count, get_preset, preset_maps

    check_out_dir(out)
    num = default_count(preset) if count is None else count
    if num < 0:
        raise ConfigError(f"--count must be a non-negative integer, got {num}")
    if seed < 0:
        raise ConfigError(f"--seed must be a non-negative integer, got {seed}")
    width = max(3, len(str(max(num - 1, 0))))
    fractions = []
    if preset in REAL_PRESETS:
        maps = iter(preset_maps(preset, count=num))
        make = lambda index: next(maps)  # noqa: E731
    else:
        config = get_preset(preset)
        make = lambda index: generate_map(  # noqa: E731
            config, map_seed(seed, index), name=f"{preset}_{index:03d}"
        )
    for index in tqdm(range(num), desc=f"{preset} maps", unit="map"):
        aoi_map = make(index)
        if preset not in REAL_PRESETS:
            aoi_map.meta.update(base_seed=seed, index=index, preset=preset)
        save_map(out / f"map_{index:0{width}d}.npz", aoi_map)
        fractions.append(aoi_map.aoi_fraction())
    mean = sum(fractions) / len(fractions) if fractions else 0.0
    typer.echo(f"wrote {num} {preset} map(s) to {out} (mean AoI fraction {mean:.3f})")


@app.command("import")
def import_(
    path: Annotated[
        Path, typer.Argument(help="Image (png/jpg/jpeg), GeoTIFF (tif/tiff) or GeoJSON.")
    ],
    out: Annotated[Path, typer.Option("--out", help="The map file to write (.npz).")],
    grid: Annotated[
        str | None, typer.Option("--grid", help="Map size ROWSxCOLS [default: 180x180].")
    ] = None,
    cell_m: Annotated[
        float | None,
        typer.Option(
            "--cell-m",
            help="Cell side on the ground in metres, instead of --grid: the grid follows the "
            "georeferenced image's extent (a strip gives a rectangular map).",
        ),
    ] = None,
    rgb_box: Annotated[
        str | None,
        typer.Option(
            "--rgb-box",
            help="Inclusive RGB rule R,G,B:R,G,B (low:high), e.g. 230,0,0:255,160,160 for red.",
        ),
    ] = None,
    hsv_box: Annotated[
        str | None,
        typer.Option(
            "--hsv-box",
            help="Inclusive HSV rule H,S,V:H,S,V in OpenCV's scale (H 0-179, S,V 0-255); a hue "
            "range with low > high wraps around. E.g. 90,50,50:135,255,255 for blue tarps.",
        ),
    ] = None,
    window: Annotated[
        str | None,
        typer.Option(
            "--window", help="GeoJSON only: LON,LAT,KM window centre (degrees) and side (km)."
        ),
    ] = None,
    band: Annotated[
        int | None,
        typer.Option("--band", help="GeoTIFF only: 1-based band holding probabilities in [0, 1]."),
    ] = None,
    supersample: Annotated[
        int, typer.Option("--supersample", help="GeoJSON only: sub-pixels per cell side.")
    ] = 8,
    truth: Annotated[
        Path | None,
        typer.Option(
            "--truth",
            help="Images only: GeoJSON polygons (e.g. building footprints) as the truth; the "
            "colour rule becomes the detector, scored against them.",
        ),
    ] = None,
    min_px_per_cell: Annotated[
        int,
        typer.Option(
            "--min-px-per-cell",
            help="Read the coarsest overview whose cells still span N pixels a side (faster on "
            "large cells; 0: always full resolution).",
        ),
    ] = 0,
    nofly: Annotated[
        Path | None,
        typer.Option(
            "--nofly",
            help="GeoJSON only: a GeoJSON of no-fly polygons (lon/lat); a cell any of them "
            "touches is closed to flight.",
        ),
    ] = None,
) -> None:
    """Turn imagery into a map: per cell, the fraction of pixels passing the rule (or covered)."""
    from aoisearch.fileio import check_out_file
    from aoisearch.scenario.importers import import_file
    from aoisearch.scenario.io import save_map

    check_out_file(out)
    aoi_map = import_file(
        path,
        grid=None if grid is None else parse_grid(grid),
        cell_m=cell_m,
        rgb_box=None if rgb_box is None else parse_box(rgb_box, "--rgb-box"),
        hsv_box=None if hsv_box is None else parse_box(hsv_box, "--hsv-box"),
        window=None if window is None else parse_window(window),
        band=band,
        supersample=supersample,
        min_px_per_cell=min_px_per_cell,
    )
    if truth is not None:
        from aoisearch.scenario.footprints import with_polygon_truth

        if path.suffix.lower() in (".geojson", ".json"):
            raise ConfigError("--truth applies to images: the GeoJSON is already the truth")
        aoi_map = with_polygon_truth(aoi_map, truth)
        scores = aoi_map.meta["detector"]["scores"]
        typer.echo(
            f"detector (colour rule) against {truth.name}: precision {scores['precision']:.3f}, "
            f"recall {scores['recall']:.3f} over {int(scores['truth_cells'])} truth cells "
            f"(cells > {scores['threshold']:g})"
        )
    if nofly is not None:
        from aoisearch.scenario.zones import import_nofly_geojson

        aoi_map = import_nofly_geojson(aoi_map, nofly)
    save_map(out, aoi_map)
    size = aoi_map.meta.get("cell_size_m")
    where = (
        f"; {size[0]:.3g} x {size[1]:.3g} m cells, CRS {_short_crs(aoi_map.meta['crs'])}"
        if size and aoi_map.meta.get("crs")
        else "; not georeferenced (plan it with --origin and --cell-m)"
    )
    typer.echo(
        f"wrote {out}: {aoi_map.height} x {aoi_map.width} cells, mean value "
        f"{float(aoi_map.truth.mean()):.4f}, AoI fraction {aoi_map.aoi_fraction():.4f}{where}"
    )


def _short_crs(crs: str) -> str:
    return crs if len(crs) < 60 else crs[:57] + "..."


@app.command()
def show(
    path: Annotated[Path, typer.Argument(help="A map file (.npz).")],
    out: Annotated[Path, typer.Option("--out", help="The picture to write (.png, .pdf or .svg).")],
) -> None:
    """Draw a map's truth and detector side by side, with a colour bar."""
    from aoisearch.fileio import check_out_file
    from aoisearch.scenario.io import load_map
    from aoisearch.scenario.viewer import render_map

    check_out_file(out)
    render_map(load_map(path), out)
    typer.echo(f"wrote {out}")


@app.command()
def presets() -> None:
    """List the presets with what each one is."""
    from aoisearch.scenario.presets import PRESET_SUMMARIES

    for name, summary in PRESET_SUMMARIES.items():
        typer.echo(f"{name:10s} {summary}")
