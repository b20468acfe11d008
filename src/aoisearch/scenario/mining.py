"""The ``mining`` presets: 8 × 8 km windows of the packaged Madre de Dios 2024 mining polygons.

The paper's Task 2 flies over five Peruvian regions of illegal gold mining. We stand in for them
with five non-overlapping 8 × 8 km windows of Earth Genome's 2024 Amazon Mining Watch polygons
(``madre_de_dios_2024.geojson``, CC BY 4.0), found deterministically:

1. project every polygon to UTM zone 19S (EPSG:32719, which holds the whole data set) and
   rasterise it at ``SEARCH_RESOLUTION_M``;
2. score every candidate window centre on a ``CANDIDATE_STEP_KM`` grid by the mined fraction of its
   window (an integral image makes each score O(1));
3. choose five windows, dropping after each choice every candidate whose window would overlap it
   (with a ``SEPARATION_MARGIN_KM`` margin for the small difference between UTM and each window's
   own projection):

   - ``mining`` (selection ``"stratified"``, the default): real survey areas hold far less mining
     than the densest spots, so the windows are stratified across mined fractions of
     ``STRATA_RANGE`` = 3–30 %: the range is cut into ``NUM_WINDOWS`` log-spaced strata and each
     stratum takes, densest stratum first, the candidate whose fraction is nearest the stratum's
     geometric centre (about 3.8, 6, 9.5, 15 and 24 %; ties by position);
   - ``mining-dense`` (selection ``"dense"``, the first round's preset): the five densest
     windows (45–64 % AoI cells), where every method's job is full coverage;
   - training windows (selection ``"train"``, no preset: the belief of ``viewplan`` is trained
     and validated on them, :mod:`aoisearch.training.belief_train`): after the windows of both
     test sets above are taken, ``TRAIN_ROUNDS`` more rounds over the same strata, so they
     overlap no test window. Rounds 1-7 take one window per stratum; the densest stratum has
     no free window left after round 7 and the others run out one by one, so rounds 8-12 take
     one window from each stratum that still has one (52 windows in all; each window's
     ``meta["round"]`` says its round);

4. rasterise each chosen window with :func:`aoisearch.scenario.geo.import_geojson` (180 × 180).

The results are cached in ``data/mining_windows.npz`` (stratified),
``data/mining_dense_windows.npz`` and ``data/mining_train_windows.npz`` so that loading needs
neither rasterio nor the search;
:func:`build_mining_preset` rebuilds them (a test checks each cache equals a rebuild).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.scenario.io import atomic_savez
from aoisearch.scenario.resources import data_dir, data_path
from aoisearch.scenario.types import AoiMap

MINING_GEOJSON = "madre_de_dios_2024.geojson"
MINING_CACHE = "mining_windows.npz"
SELECTIONS: dict[str, str] = {
    "stratified": MINING_CACHE,
    "dense": "mining_dense_windows.npz",
    "train": "mining_train_windows.npz",
}
"""Window selection -> its cache file in ``data/``."""
NUM_WINDOWS = 5
TRAIN_ROUNDS = 12
"""Training windows: up to this many per stratum (``selection="train"``; 52 windows)."""
STRATA_RANGE = (0.03, 0.30)
"""Mined fractions (of the coarse search raster) the stratified windows are spread over."""
WINDOW_KM = 8.0
GRID = (180, 180)
SUPERSAMPLE = 8
SEARCH_CRS = "EPSG:32719"
SEARCH_RESOLUTION_M = 100.0
CANDIDATE_STEP_KM = 1.0
SEPARATION_MARGIN_KM = 0.2
CITATION = "Earth Genome, Amazon Mining Watch 2024 (CC BY 4.0)"


def _check_selection(selection: str) -> None:
    if selection not in SELECTIONS:
        raise ConfigError(
            f"mining window selection must be one of {', '.join(SELECTIONS)}; got {selection!r}"
        )


def _stratum_order(fractions: np.ndarray) -> list[np.ndarray]:
    """Candidate order of each log-spaced stratum of STRATA_RANGE, densest stratum first."""
    low, high = np.log(STRATA_RANGE[0]), np.log(STRATA_RANGE[1])
    edges = np.exp(np.linspace(low, high, NUM_WINDOWS + 1))
    orders = []
    for k in range(NUM_WINDOWS - 1, -1, -1):
        centre = np.sqrt(edges[k] * edges[k + 1])
        inside = np.flatnonzero((fractions >= edges[k]) & (fractions < edges[k + 1]))
        gap = np.abs(np.log(np.maximum(fractions[inside], 1e-9)) - np.log(centre))
        orders.append(inside[np.lexsort((inside, gap))])  # nearest the centre, ties by position
    return orders


def find_mining_windows(
    geojson: str | Path | None = None, *, selection: str = "stratified"
) -> list[dict[str, float]]:
    """The centres of ``NUM_WINDOWS`` non-overlapping windows (densest first; "train": round by
    round over the strata).

    Args:
        geojson: the polygons (default: the packaged file).
        selection: ``"stratified"`` (across STRATA_RANGE), ``"dense"`` (the densest windows) or
            ``"train"`` (further stratified windows away from those of both).

    Returns:
        One dict per window: ``lon``, ``lat`` (centre, degrees) and ``search_fraction`` (the mined
        fraction measured by the coarse search raster); "train" windows also their ``round``.
    """
    from aoisearch.scenario.geo import _require, rasterise_coverage, read_geojson_polygons

    shapely = _require("shapely")
    pyproj = _require("pyproj")
    polygons = read_geojson_polygons(geojson if geojson is not None else data_path(MINING_GEOJSON))
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", SEARCH_CRS, always_xy=True)
    projected = [
        shapely.transform(p, lambda xy: np.column_stack(to_utm.transform(xy[:, 0], xy[:, 1])))
        for p in polygons
    ]
    res = SEARCH_RESOLUTION_M
    window_px = round(WINDOW_KM * 1000.0 / res)
    step_px = round(CANDIDATE_STEP_KM * 1000.0 / res)
    west, south, east, north = shapely.total_bounds(np.array(projected, dtype=object))
    # Pad by half a window so that windows centred on the data's edge are scored correctly.
    pad = window_px // 2 * res
    west, south = np.floor((west - pad) / res) * res, np.floor((south - pad) / res) * res
    east, north = np.ceil((east + pad) / res) * res, np.ceil((north + pad) / res) * res
    shape = (round((north - south) / res), round((east - west) / res))
    mask = rasterise_coverage(projected, (west, south, east, north), shape).astype(np.int64)

    integral = np.zeros((shape[0] + 1, shape[1] + 1), dtype=np.int64)
    integral[1:, 1:] = mask.cumsum(0).cumsum(1)
    tops = np.arange(0, shape[0] - window_px + 1, step_px)
    lefts = np.arange(0, shape[1] - window_px + 1, step_px)
    t, left = np.meshgrid(tops, lefts, indexing="ij")
    sums = (
        integral[t + window_px, left + window_px]
        - integral[t, left + window_px]
        - integral[t + window_px, left]
        + integral[t, left]
    ).ravel()
    # Window centres in UTM metres (row 0 is the northern edge of the raster).
    centre_x = west + (left.ravel() + window_px / 2) * res
    centre_y = north - (t.ravel() + window_px / 2) * res
    min_gap = (WINDOW_KM + SEPARATION_MARGIN_KM) * 1000.0
    chosen: list[int] = []

    def free(index: int) -> bool:
        return all(
            abs(centre_x[index] - centre_x[c]) >= min_gap
            or abs(centre_y[index] - centre_y[c]) >= min_gap
            for c in chosen
        )

    def pick_dense() -> list[int]:
        order = np.lexsort((np.arange(sums.size), -sums))  # densest first, ties by position
        picks = []
        for index in order:
            if free(int(index)):
                chosen.append(int(index))
                picks.append(int(index))
                if len(picks) == NUM_WINDOWS:
                    break
        return picks

    def pick_strata(rounds: int, strict: bool) -> list[tuple[int, int]]:
        picks = []
        orders = _stratum_order(sums / window_px**2)
        for round_ in range(1, rounds + 1):
            for order in orders:
                pick = next((int(i) for i in order if free(int(i))), None)
                if pick is None:
                    if strict:
                        raise MapFormatError(
                            "a mining stratum has no free window; widen STRATA_RANGE"
                        )
                    continue
                chosen.append(pick)
                picks.append((pick, round_))
        return picks

    if selection == "dense":
        picked = [(index, 0) for index in pick_dense()]
    elif selection == "stratified":
        picked = pick_strata(1, strict=True)
    else:  # training windows: away from both test sets' windows
        pick_strata(1, strict=True)
        pick_dense()
        picked = pick_strata(TRAIN_ROUNDS, strict=False)
    to_lonlat = pyproj.Transformer.from_crs(SEARCH_CRS, "EPSG:4326", always_xy=True)
    windows = []
    for index, round_ in picked:
        lon, lat = to_lonlat.transform(centre_x[index], centre_y[index])
        window = {
            "lon": round(float(lon), 5),
            "lat": round(float(lat), 5),
            "search_fraction": float(sums[index]) / window_px**2,
        }
        if selection == "train":
            window["round"] = round_
        windows.append(window)
    return windows


def build_mining_preset(
    *,
    write: bool = True,
    geojson: str | Path | None = None,
    out: str | Path | None = None,
    selection: str = "stratified",
) -> list[AoiMap]:
    """Search the windows, rasterise them, and (by default) rewrite the packaged cache.

    Args:
        write: write the cache (``out``, default ``data/`` + ``SELECTIONS[selection]``).
        geojson: the polygons (default: the packaged file).
        out: where to write the cache.
        selection: ``"stratified"`` (the ``mining`` preset), ``"dense"`` (``mining-dense``) or
            ``"train"`` (the belief's training windows).

    Returns:
        The maps in the order of :func:`find_mining_windows`.
    """
    from aoisearch.scenario.geo import import_geojson

    _check_selection(selection)
    source = Path(geojson) if geojson is not None else data_path(MINING_GEOJSON)
    prefix = {"stratified": "mining", "dense": "mining_dense", "train": "mining_train"}[selection]
    maps = []
    for rank, window in enumerate(find_mining_windows(source, selection=selection), start=1):
        aoi_map = import_geojson(
            source,
            window=(window["lon"], window["lat"], WINDOW_KM),
            grid=GRID,
            supersample=SUPERSAMPLE,
        )
        meta = dict(aoi_map.meta)
        meta.update(
            source="mining",
            name=f"{prefix}_{rank}",
            selection=selection,
            path=source.name,  # the packaged file name, so the cache does not depend on the tree
            rank=rank,
            search_fraction=window["search_fraction"],
            citation=CITATION,
        )
        if "round" in window:
            meta["round"] = window["round"]
        maps.append(AoiMap(truth=aoi_map.truth, detector=aoi_map.detector, meta=meta))
    if write:
        target = Path(out) if out is not None else data_dir() / SELECTIONS[selection]
        atomic_savez(
            target,
            truth=np.stack([m.truth for m in maps]),
            meta=np.array(json.dumps([m.meta for m in maps], sort_keys=True)),
        )
    return maps


def load_mining_maps(
    path: str | Path | None = None, *, selection: str = "stratified"
) -> list[AoiMap]:
    """The cached mining maps (densest first; "train": by rounds); ``detector == truth``.

    Args:
        path: a cache file (default: the packaged cache of ``selection``).
        selection: ``"stratified"`` (the ``mining`` preset), ``"dense"`` (``mining-dense``) or
            ``"train"`` (the belief's training windows).

    Raises:
        MapFormatError: the cache is missing or corrupt (rebuild it with ``build_mining_preset()``).
    """
    _check_selection(selection)
    path = Path(path) if path is not None else data_dir() / SELECTIONS[selection]
    try:
        with np.load(path, allow_pickle=False) as archive:
            truth = archive["truth"]
            metas: list[dict[str, Any]] = json.loads(str(archive["meta"]))
    except (OSError, KeyError, ValueError) as exc:
        raise MapFormatError(
            f"the mining cache {str(path)!r} is missing or corrupt ({exc}); rebuild it with "
            f"aoisearch.scenario.mining.build_mining_preset()"
        ) from exc
    if truth.ndim != 3 or len(metas) != truth.shape[0]:
        raise MapFormatError(f"the mining cache {str(path)!r} has inconsistent arrays")
    return [
        AoiMap(truth=t.copy(), detector=t.copy(), meta=m) for t, m in zip(truth, metas, strict=True)
    ]
