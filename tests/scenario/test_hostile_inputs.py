"""Hostile map files and GeoJSON: clear messages, never a pickle hint; fuzzed bytes never crash.

The fuzz tests feed any bytes (random, and mutations of a valid file: flipped bytes, cuts,
splices) to :func:`load_map` and :func:`import_geojson`: the result is a valid map or an
:class:`~aoisearch.errors.AoiSearchError`, never another exception.
"""

from __future__ import annotations

import io
import json
import pickle
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aoisearch.errors import AoiSearchError, ImportFailedError, MapFormatError
from aoisearch.scenario import AoiMap, load_map, save_map

pytest.importorskip("shapely")
pytest.importorskip("rasterio")
from aoisearch.scenario.geo import import_geojson

WINDOW = (-60.0, -3.0, 2.0)
_FIXTURE_OK = [HealthCheck.function_scoped_fixture]  # tmp_path is reused: each example rewrites it
FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=_FIXTURE_OK)
FUZZ_SMALL = settings(max_examples=60, deadline=None, suppress_health_check=_FIXTURE_OK)


def _valid_npz() -> bytes:
    buf = io.BytesIO()
    truth = np.zeros((6, 7), np.float32)
    truth[2:4, 3:5] = 0.8
    np.savez_compressed(buf, truth=truth, detector=truth, meta=np.array(json.dumps({"n": 1})))
    return buf.getvalue()


def _square(lon: float, lat: float, d: float) -> list[list[float]]:
    return [[lon - d, lat - d], [lon + d, lat - d], [lon + d, lat + d], [lon - d, lat + d],
            [lon - d, lat - d]]  # fmt: skip


def _collection(*rings: list[list[float]]) -> dict:
    return {
        "type": "FeatureCollection",
        "features": [
            {
                "type": "Feature",
                "properties": {},
                "geometry": {"type": "Polygon", "coordinates": [r]},
            }
            for r in rings
        ],
    }


VALID_NPZ = _valid_npz()
VALID_GEOJSON = json.dumps(_collection(_square(-60.0, -3.0, 0.002))).encode()


# ---------------------------------------------------------------------------------- .npz files
def test_a_text_file_named_npz_is_called_a_text_file_not_a_pickle(tmp_path: Path) -> None:
    path = tmp_path / "notes.npz"
    path.write_text("truth,detector\n0.1,0.2\n")
    with pytest.raises(MapFormatError, match="is a text file") as info:
        load_map(path)
    assert "pickle" not in str(info.value) and "allow_pickle" not in str(info.value)


def test_a_pickle_is_named_and_never_loaded(tmp_path: Path) -> None:
    path = tmp_path / "evil.npz"
    path.write_bytes(pickle.dumps({"truth": [[0.0]]}))
    with pytest.raises(MapFormatError, match=r"is a Python pickle.*never loads pickles") as info:
        load_map(path)
    assert "allow_pickle" not in str(info.value)


def test_an_object_array_inside_an_npz_never_suggests_allow_pickle(tmp_path: Path) -> None:
    path = tmp_path / "obj.npz"
    np.savez(path, truth=np.array([{"a": 1}], dtype=object), detector=np.zeros((2, 2)), meta="{}")
    with pytest.raises(MapFormatError, match=r"pickled .*never loads") as info:
        load_map(path)
    assert "allow_pickle" not in str(info.value)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (b"", "is empty"),
        (b"\x00\x01\x02garbage\xff", "not a zip archive"),
        (VALID_NPZ[: len(VALID_NPZ) // 2], "damaged .npz"),
        (b"PK\x03\x04" + b"\x00" * 40, "damaged .npz"),
    ],
)
def test_damaged_files_are_named(tmp_path: Path, content: bytes, match: str) -> None:
    path = tmp_path / "m.npz"
    path.write_bytes(content)
    with pytest.raises(MapFormatError, match=match):
        load_map(path)


def test_a_zip_that_is_not_an_npz(tmp_path: Path) -> None:
    path = tmp_path / "m.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("readme.txt", "hello")
    with pytest.raises(MapFormatError, match="lacks key"):
        load_map(path)


def _load_bytes(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "fuzz.npz"
    path.write_bytes(data)
    try:
        result = load_map(path)
    except AoiSearchError:
        return
    assert isinstance(result, AoiMap)


def _mutations(valid: bytes) -> st.SearchStrategy[bytes]:
    flips = st.lists(
        st.tuples(st.integers(0, len(valid) - 1), st.integers(0, 255)), min_size=1, max_size=8
    ).map(lambda edits: _apply(valid, edits))
    cuts = st.integers(0, len(valid)).map(lambda n: valid[:n])
    splices = st.tuples(st.integers(0, len(valid)), st.binary(max_size=64)).map(
        lambda t: valid[: t[0]] + t[1] + valid[t[0] :]
    )
    return st.one_of(st.binary(max_size=512), flips, cuts, splices)


def _apply(valid: bytes, edits: list[tuple[int, int]]) -> bytes:
    data = bytearray(valid)
    for at, value in edits:
        data[at] = value
    return bytes(data)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=_mutations(VALID_NPZ))
def test_fuzz_map_loader_any_bytes(tmp_path: Path, data: bytes) -> None:
    _load_bytes(tmp_path, data)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    truth=st.sampled_from(
        [np.zeros((0, 3), np.float32), np.zeros(3, np.float32), np.full((2, 2), np.nan, np.float32),
         np.full((2, 2), 2.0, np.float32), np.zeros((2, 2), np.float64), np.zeros((2, 2), "U3"),
         np.zeros((2, 2), np.complex64), np.zeros((2, 2), [("a", "f4")]), np.float32(0.5),
         np.zeros((2, 2), "datetime64[s]"), np.zeros((2, 2), bool)]
    ),
    meta=st.sampled_from([np.array("{}"), np.array("[1]"), np.array("{bad"), np.zeros(2),
                          np.array(b"{}"), np.array('{"a": NaN}'), np.array("null")]),
)  # fmt: skip
def test_fuzz_map_loader_odd_arrays(tmp_path: Path, truth: np.ndarray, meta: np.ndarray) -> None:
    buf = io.BytesIO()
    np.savez(buf, truth=truth, detector=np.zeros((2, 2), np.float32), meta=meta)
    _load_bytes(tmp_path, buf.getvalue())


# ---------------------------------------------------------------------------------- GeoJSON
def _import(tmp_path: Path, doc: object) -> AoiMap:
    path = tmp_path / "p.geojson"
    path.write_text(json.dumps(doc))
    return import_geojson(path, window=WINDOW, grid=(20, 20))


def test_a_zero_area_polygon_is_left_out_with_its_index(tmp_path: Path) -> None:
    flat = [[-60.001, -3.0], [-59.999, -3.0], [-60.0, -3.0], [-60.001, -3.0]]
    with pytest.warns(UserWarning, match="feature 1 has zero area"):
        m = _import(tmp_path, _collection(_square(-59.995, -2.995, 0.0005), flat))
    line_cells = m.truth[9:11, :]  # the zero-area "polygon" lies on the window's middle row
    assert not line_cells.any(), "a zero-area polygon marked cells"
    with (
        pytest.raises(ImportFailedError, match="no Polygon or MultiPolygon geometry of positive"),
        warnings.catch_warnings(),
    ):
        warnings.simplefilter("ignore")
        _import(tmp_path, _collection(flat))


def test_a_self_intersecting_polygon_is_repaired_with_a_warning(tmp_path: Path) -> None:
    bowtie = [[-60.002, -3.002], [-59.998, -2.998], [-59.998, -3.002], [-60.002, -2.998],
              [-60.002, -3.002]]  # fmt: skip
    with pytest.warns(UserWarning, match=r"feature 0 is not a valid polygon \(Self-intersection"):
        m = _import(tmp_path, _collection(bowtie))
    assert m.truth.sum() > 0


@pytest.mark.parametrize(
    ("ring", "match"),
    [
        (
            _square(500_000.0, 9_600_000.0, 10.0),
            r"feature 1: vertex 0 \(lon 499990, lat 9\.59999e\+06\)",
        ),
        (_square(-3.0, -160.0, 0.01), r"feature 1: vertex 0 .*outside WGS84's ranges"),
        ([[-60.0, -3.0], [-59.9, -3.0], [-59.9, float("nan")], [-60.0, -3.0]], "2 is not a finite"),
    ],
)
def test_coordinates_outside_wgs84_are_refused(tmp_path: Path, ring: list, match: str) -> None:
    with pytest.raises(ImportFailedError, match=match):
        _import(tmp_path, _collection(_square(-60.0, -3.0, 0.001), ring))


def _import_bytes(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "fuzz.geojson"
    path.write_bytes(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            result = import_geojson(path, window=WINDOW, grid=(8, 8), supersample=2)
        except AoiSearchError:
            return
    assert isinstance(result, AoiMap)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=_mutations(VALID_GEOJSON))
def test_fuzz_geojson_importer_any_bytes(tmp_path: Path, data: bytes) -> None:
    _import_bytes(tmp_path, data)


_json = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=5),
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4)
    ),
    max_leaves=20,
)
_coords = st.lists(
    st.lists(
        st.one_of(st.floats(-400, 400), st.integers(-200, 200), _json), min_size=0, max_size=3
    ),
    max_size=6,
)


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    doc=st.one_of(
        _json,
        st.builds(
            lambda kind, rings, features_kind: {
                "type": features_kind,
                "features": [{"type": "Feature", "geometry": {"type": kind, "coordinates": rings}}],
                "geometry": {"type": kind, "coordinates": rings},
                "coordinates": rings,
            },
            st.sampled_from(["Polygon", "MultiPolygon", "Point", "LineString", 5, None]),
            st.one_of(
                st.lists(_coords, max_size=3),
                st.lists(st.lists(_coords, max_size=2), max_size=2),
                _json,
            ),
            st.sampled_from(["FeatureCollection", "Feature", "Polygon", "MultiPolygon"]),
        ),
    )
)
def test_fuzz_geojson_importer_odd_structures(tmp_path: Path, doc: object) -> None:
    _import_bytes(tmp_path, json.dumps(doc, allow_nan=True).encode())


def test_deeply_nested_json_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "deep.geojson"
    path.write_bytes(b"[" * 100_000 + b"]" * 100_000)
    with pytest.raises(ImportFailedError, match="is not valid GeoJSON"):
        import_geojson(path, window=WINDOW, grid=(8, 8))


def test_a_valid_file_still_loads(tmp_path: Path) -> None:
    m = AoiMap(truth=np.zeros((2, 2), np.float32), detector=np.zeros((2, 2), np.float32))
    save_map(tmp_path / "ok.npz", m)
    assert load_map(tmp_path / "ok.npz").shape == (2, 2)
