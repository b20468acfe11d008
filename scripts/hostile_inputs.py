"""Feed aoisearch bad inputs as a new user would, and print what it said, as a Markdown table.

Each case runs the real command in-process (typer's runner, the same ``error: ...`` text the
``aoisearch`` entry point prints) or the public Python API. A case passes when aoisearch answers
with one of its own errors (or a usage error of the command line, or a warning where the input is
legal but dubious); anything else is reported as UNHANDLED. Run::

    PYTHONPATH=src python scripts/hostile_inputs.py > hostile.md
"""

from __future__ import annotations

import gzip
import io
import json
import os
import pickle
import sys
import tempfile
import warnings
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import AoiSearchError

ROOT = Path(tempfile.mkdtemp(prefix="hostile-"))
runner = CliRunner()
Case = tuple[str, str, Callable[[], str]]


def _short(text: str) -> str:
    text = " ".join(text.replace(str(ROOT), "<tmp>").split())
    return (text[:230] + "…") if len(text) > 230 else text


def cli(*args: str) -> Callable[[], str]:
    def run() -> str:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = runner.invoke(app, [str(a) for a in args])
        exc = result.exception
        warned = [f"warning: {w.message}" for w in caught if issubclass(w.category, UserWarning)]
        if isinstance(exc, AoiSearchError):
            return f"error: {exc}"
        if isinstance(exc, SystemExit) or exc is None:
            if result.exit_code == 0:
                return "; ".join(warned) or "OK (accepted): " + result.output.strip()[-120:]
            lines = [ln.strip(" │╭╰─") for ln in result.output.splitlines()]
            useful = [ln for ln in lines if ln and not ln.startswith(("Usage", "Try"))]
            return f"usage error (exit {result.exit_code}): {' '.join(useful)}"
        return f"UNHANDLED {type(exc).__name__}: {exc}"

    return run


def api(call: Callable[[], object]) -> Callable[[], str]:
    def run() -> str:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                call()
            except AoiSearchError as exc:
                return f"error: {exc}"
            except Exception as exc:
                return f"UNHANDLED {type(exc).__name__}: {exc}"
        warned = [f"warning: {w.message}" for w in caught if issubclass(w.category, UserWarning)]
        return "; ".join(warned) or "OK (accepted)"

    return run


def file(name: str, data: bytes | str) -> Path:
    path = ROOT / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def npz(name: str, **arrays: object) -> Path:
    path = ROOT / name
    np.savez(path, **arrays)  # type: ignore[arg-type]
    return path


def good_arrays() -> dict[str, object]:
    truth = np.zeros((20, 20), np.float32)
    truth[5:9, 5:9] = 0.9
    return {"truth": truth, "detector": truth.copy(), "meta": np.array(json.dumps({"name": "g"}))}


def geojson(name: str, doc: object) -> Path:
    return file(name, json.dumps(doc, allow_nan=True))


def poly(*rings: list) -> dict:
    return {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "geometry": {"type": "Polygon", "coordinates": [r]}} for r in rings
        ],
    }


SQ = [[-60.01, -3.01], [-59.99, -3.01], [-59.99, -2.99], [-60.01, -2.99], [-60.01, -3.01]]
WINDOW = "-60,-3,4"


def show(path: Path) -> Callable[[], str]:
    return cli("scenario", "show", path, "--out", ROOT / "o.png")


def geo_import(path: Path, window: str = WINDOW, *extra: str) -> Callable[[], str]:
    return cli(
        "scenario",
        "import",
        path,
        "--out",
        ROOT / "g.npz",
        "--window",
        window,
        "--grid",
        "20x20",
        *extra,
    )


def toml(name: str, replace: tuple[str, str] | None = None, text: str | None = None) -> Path:
    from aoisearch.training.presets import get_preset, preset_to_toml

    body = preset_to_toml(get_preset("navigate", "fast")) if text is None else text
    if replace is not None:
        assert replace[0] in body, replace[0]
        body = body.replace(replace[0], replace[1], 1)
    return file(name, body)


def train(config: Path, *extra: str) -> Callable[[], str]:
    return cli(
        "train",
        "navigate",
        "--config",
        config,
        "--out",
        ROOT / "run",
        "--steps",
        "64",
        "--no-progress",
        *extra,
    )


def cases() -> list[Case]:
    good = npz("good.npz", **good_arrays())
    bad_crc = bytearray(good.read_bytes())
    bad_crc[60] ^= 0xFF
    zipped = io.BytesIO()
    with zipfile.ZipFile(zipped, "w") as z:
        z.writestr("truth.npy", b"not an npy header")
        z.writestr("detector.npy", b"x")
        z.writestr("meta.npy", b"x")
    from PIL import Image

    png = io.BytesIO()
    Image.new("RGB", (4, 4)).save(png, format="PNG")
    mixed = ROOT / "mixed"
    mixed.mkdir()
    (mixed / "a.npz").write_bytes(good.read_bytes())
    (mixed / "b.npz").write_bytes(b"oops")
    (ROOT / "nomaps").mkdir()
    taken = file("taken.txt", "x")
    g = good_arrays()
    return [
        # ------------------------------------------------------------- map files
        ("map", "empty file named .npz", show(file("empty.npz", b""))),
        ("map", ".npy array renamed .npz", show(file("arr.npz", _npy()))),
        (
            "map",
            "pickle (protocol 4) renamed .npz",
            show(file("p4.npz", pickle.dumps({"a": 1}, 4))),
        ),
        (
            "map",
            "pickle (protocol 0, text) renamed .npz",
            show(file("p0.npz", pickle.dumps([1], 0))),
        ),
        ("map", "gzip file renamed .npz", show(file("gz.npz", gzip.compress(b"hello")))),
        ("map", "PNG renamed .npz", show(file("png.npz", png.getvalue()))),
        ("map", "npz cut in half", show(file("half.npz", good.read_bytes()[:300]))),
        (
            "map",
            "npz with a flipped byte (bad CRC / deflate)",
            show(file("crc.npz", bytes(bad_crc))),
        ),
        ("map", "zip whose members are not .npy", show(file("zip.npz", zipped.getvalue()))),
        ("map", "zip of unrelated files", show(_zip_readme())),
        ("map", "truth float64", show(npz("f64.npz", **{**g, "truth": np.zeros((20, 20))}))),
        (
            "map",
            "truth 3-D",
            show(npz("3d.npz", **{**g, "truth": np.zeros((2, 20, 20), np.float32)})),
        ),
        ("map", "truth with NaN", show(npz("nan.npz", **{**g, "truth": _with(np.nan)}))),
        ("map", "truth value 1.5", show(npz("big.npz", **{**g, "truth": _with(1.5)}))),
        ("map", "truth value -0.1", show(npz("neg.npz", **{**g, "truth": _with(-0.1)}))),
        (
            "map",
            "truth/detector shapes differ",
            show(npz("shape.npz", **{**g, "detector": np.zeros((20, 21), np.float32)})),
        ),
        (
            "map",
            "zero-size truth (0 x 20)",
            show(npz("zero.npz", **{**g, "truth": np.zeros((0, 20), np.float32)})),
        ),
        ("map", "meta not JSON", show(npz("meta1.npz", **{**g, "meta": np.array("{bad")}))),
        ("map", "meta a JSON list", show(npz("meta2.npz", **{**g, "meta": np.array("[1, 2]")}))),
        ("map", "meta a number array", show(npz("meta3.npz", **{**g, "meta": np.zeros(3)}))),
        (
            "map",
            "object array inside the npz",
            show(npz("obj.npz", **{**g, "truth": np.array([None, 1], dtype=object)})),
        ),
        ("map", "truth missing", show(npz("miss.npz", detector=g["detector"], meta=g["meta"]))),
        ("map", "map path is a folder", show(ROOT / "nomaps")),
        ("map", "map path does not exist", show(ROOT / "nothere.npz")),
        (
            "map",
            "evaluate --maps folder with no .npz",
            cli("evaluate", "--maps", ROOT / "nomaps", "--out", ROOT / "e0"),
        ),
        (
            "map",
            "evaluate --maps folder with one bad file",
            cli("evaluate", "--maps", mixed, "--out", ROOT / "e1"),
        ),
        (
            "map",
            "evaluate --maps unknown preset name",
            cli("evaluate", "--maps", "papr", "--out", ROOT / "e2"),
        ),
        # ------------------------------------------------------------- GeoJSON
        ("geojson", "not JSON", geo_import(file("a.geojson", "{not json"))),
        ("geojson", "top level is a JSON array", geo_import(file("b.geojson", "[1, 2]"))),
        (
            "geojson",
            "'features' is a number",
            geo_import(geojson("c.geojson", {"type": "FeatureCollection", "features": 5})),
        ),
        (
            "geojson",
            "polygon ring of 2 points",
            geo_import(geojson("d.geojson", poly([[-60, -3], [-60.01, -3]]))),
        ),
        (
            "geojson",
            "coordinates are strings",
            geo_import(
                geojson("e.geojson", poly([["a", "b"], ["c", "d"], ["e", "f"], ["a", "b"]]))
            ),
        ),
        (
            "geojson",
            "coordinates in UTM metres",
            geo_import(geojson("f.geojson", poly([[x * 1e5, y * 1e6] for x, y in SQ]))),
        ),
        (
            "geojson",
            "latitude 95",
            geo_import(geojson("g.geojson", poly([[x, y + 98] for x, y in SQ]))),
        ),
        (
            "geojson",
            "NaN coordinate",
            geo_import(geojson("h.geojson", poly([*SQ[:2], [float("nan"), -3.0], SQ[0]]))),
        ),
        (
            "geojson",
            "self-intersecting (bow-tie) polygon",
            geo_import(geojson("i.geojson", poly([SQ[0], SQ[2], SQ[1], SQ[3], SQ[0]]))),
        ),
        (
            "geojson",
            "only Point geometries",
            geo_import(geojson("j.geojson", {"type": "Point", "coordinates": [-60, -3]})),
        ),
        (
            "geojson",
            "geometry null",
            geo_import(
                geojson(
                    "k.geojson",
                    {
                        "type": "FeatureCollection",
                        "features": [{"type": "Feature", "geometry": None}],
                    },
                )
            ),
        ),
        (
            "geojson",
            "window far from the data",
            geo_import(geojson("l.geojson", poly(SQ)), "10,10,4"),
        ),
        (
            "geojson",
            "window at latitude 89",
            geo_import(geojson("m.geojson", poly(SQ)), "-60,89,4"),
        ),
        ("geojson", "window side 0 km", geo_import(geojson("n.geojson", poly(SQ)), "-60,-3,0")),
        ("geojson", "window 'abc'", geo_import(geojson("o.geojson", poly(SQ)), "abc")),
        ("geojson", "JSON nested 100,000 deep", geo_import(file("p.geojson", "[" * 100000))),
        ("geojson", "non-UTF-8 bytes", geo_import(file("q.geojson", b"\xff\xfe{\x00"))),
        (
            "geojson",
            "polygon inside the window but tiny (no cell covered)",
            geo_import(
                geojson(
                    "r.geojson",
                    poly(
                        [[x * 1e-4 - 60, y * 1e-4 - 3] for x, y in [[0, 0], [1, 0], [1, 1], [0, 0]]]
                    ),
                )
            ),
        ),
        # ------------------------------------------------------------- training configs
        (
            "config",
            "recurrent = 1 (int for a bool)",
            train(toml("t1.toml", ("recurrent = true", "recurrent = 1"))),
        ),
        (
            "config",
            'lr = "0.001" (string for a float)',
            train(toml("t2.toml", ("lr = 0.0005", 'lr = "0.001"'))),
        ),
        ("config", "seed = 1.5 in [run]", train(toml("t3.toml", ("seed = 0", "seed = 1.5")))),
        (
            "config",
            "unknown key in [ddqn]",
            train(toml("t4.toml", ("[ddqn]\n", "[ddqn]\nlearning_rate = 1\n"))),
        ),
        ("config", "invalid TOML", train(file("t5.toml", "[ddqn\nlr = "))),
        ("config", "config file missing", train(ROOT / "none.toml")),
        ("config", "steps = -5 in [run]", train(toml("t6.toml", ("steps = 400000", "steps = -5")))),
        (
            "config",
            'center_on_drone = "yes"',
            train(toml("t7.toml", ("center_on_drone = true", 'center_on_drone = "yes"'))),
        ),
        ("config", "[ddqn] is a value, not a table", train(toml("t8.toml", text="ddqn = 3\n"))),
        ("config", "gamma = 1.5", train(toml("t9.toml", ("gamma = 0.97", "gamma = 1.5")))),
        # ------------------------------------------------------------- command-line options
        ("cli", "evaluate --seeds 0", cli("evaluate", "--seeds", "0", "--out", ROOT / "c1")),
        ("cli", "evaluate --steps -1", cli("evaluate", "--steps", "-1", "--out", ROOT / "c2")),
        (
            "cli",
            "evaluate --methods nosuch",
            cli("evaluate", "--methods", "nosuch", "--out", ROOT / "c3"),
        ),
        ("cli", "evaluate --batch 0", cli("evaluate", "--batch", "0", "--out", ROOT / "c4")),
        (
            "cli",
            "evaluate --backend spark",
            cli("evaluate", "--backend", "spark", "--out", ROOT / "c5"),
        ),
        ("cli", "evaluate --workers -1", cli("evaluate", "--workers", "-1", "--out", ROOT / "c6")),
        ("cli", "evaluate --seeds two", cli("evaluate", "--seeds", "two", "--out", ROOT / "c7")),
        (
            "cli",
            "evaluate --out under an existing file",
            cli("evaluate", "--maps", good, "--out", taken / "sub"),
        ),
        (
            "cli",
            "evaluate --out in /proc (not writable, even as root)",
            cli("evaluate", "--maps", good, "--out", "/proc/aoisearch"),
        ),
        (
            "cli",
            "evaluate --resume with no earlier run (legal: starts afresh)",
            cli(
                "evaluate",
                "--maps",
                good,
                "--methods",
                "lawnmower",
                "--seeds",
                "1",
                "--steps",
                "20",
                "--workers",
                "1",
                "--no-report",
                "--resume",
                "--out",
                ROOT / "c8",
            ),
        ),
        (
            "cli",
            "train navigate --steps 0",
            cli("train", "navigate", "--steps", "0", "--out", ROOT / "t0"),
        ),
        (
            "cli",
            "train navigate --steps 100 (below learning_starts)",
            cli("train", "navigate", "--steps", "100", "--out", ROOT / "t00", "--no-progress"),
        ),
        (
            "cli",
            "train navigate --preset huge",
            cli("train", "navigate", "--preset", "huge", "--out", ROOT / "t1"),
        ),
        (
            "cli",
            "train navigate --ablation no_X",
            cli("train", "navigate", "--ablation", "no_X", "--out", ROOT / "t2"),
        ),
        (
            "cli",
            "train navigate --resume --overwrite",
            cli(
                "train",
                "navigate",
                "--resume",
                "--overwrite",
                "--out",
                ROOT / "t3",
                "--steps",
                "600",
            ),
        ),
        (
            "cli",
            "scenario show --out is a folder",
            cli("scenario", "show", good, "--out", ROOT / "nomaps"),
        ),
        (
            "cli",
            "scenario generate --count -1",
            cli("scenario", "generate", "--count", "-1", "--out", ROOT / "s1"),
        ),
        (
            "cli",
            "scenario generate --preset nosuch",
            cli("scenario", "generate", "--preset", "nosuch", "--out", ROOT / "s2"),
        ),
        (
            "cli",
            "scenario import --grid 0x5",
            geo_import(geojson("s.geojson", poly(SQ)), WINDOW, "--grid", "0x5"),
        ),
        (
            "cli",
            "scenario import --grid abc",
            geo_import(geojson("u.geojson", poly(SQ)), WINDOW, "--grid", "abc"),
        ),
        (
            "cli",
            "plan --out is a folder",
            cli("plan", "--out", ROOT / "nomaps", "--method", "lawnmower", "--maps", good),
        ),
        (
            "cli",
            "plan --method nosuch",
            cli("plan", "--out", ROOT / "x.plan", "--method", "nosuch", "--maps", good),
        ),
        # ------------------------------------------------------------- weights / checkpoints
        ("weights", "load_checkpoint of a missing stem", api(lambda: _ckpt(ROOT / "none"))),
        (
            "weights",
            "checkpoint JSON that is not JSON",
            api(lambda: _ckpt(_stem("w1", json_text="{"))),
        ),
        (
            "weights",
            "checkpoint JSON of another format",
            api(lambda: _ckpt(_stem("w2", json_text='{"format": "x"}'))),
        ),
        ("weights", "safetensors file truncated", api(lambda: _ckpt(_stem("w3", cut=True)))),
        (
            "weights",
            "weights of another step than the JSON",
            api(lambda: _ckpt(_stem("w4", step=9))),
        ),
        ("weights", "a pickle renamed .safetensors", api(lambda: _ckpt(_stem("w5", pickled=True)))),
    ]


def _npy() -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.zeros((3, 3), np.float32))
    return buf.getvalue()


def _zip_readme() -> Path:
    path = ROOT / "readme.npz"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("readme.txt", "hello")
    return path


def _with(value: float) -> np.ndarray:
    grid = np.zeros((20, 20), np.float32)
    grid[3, 4] = value
    return grid


def _stem(
    name: str,
    *,
    json_text: str | None = None,
    cut: bool = False,
    step: int | None = None,
    pickled: bool = False,
) -> Path:
    import torch

    from aoisearch.agents.checkpoint import paths, save_checkpoint

    stem = ROOT / "ckpt" / name
    meta = {
        "task": "navigate",
        "step": 3,
        "network": {},
        "state_size": 1,
        "map_side": 1,
        "num_actions": 5,
    }
    save_checkpoint(stem, {"w": torch.zeros(3)}, meta)
    w, _, j = paths(stem)
    if json_text is not None:
        j.write_text(json_text)
    if cut:
        w.write_bytes(w.read_bytes()[:20])
    if step is not None:
        j.write_text(j.read_text().replace('"step": 3', f'"step": {step}'))
    if pickled:
        w.write_bytes(pickle.dumps({"w": [0.0]}))
    return stem


def _ckpt(stem: Path) -> None:
    from aoisearch.agents.checkpoint import load_checkpoint

    load_checkpoint(stem)


def main() -> int:
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    rows = []
    for kind, what, run in cases():
        message = _short(run())
        rows.append((kind, what, message))
    unhandled = sum(
        m.startswith(("UNHANDLED", "OK (accepted)")) and "(legal" not in w for _, w, m in rows
    )
    print("| # | kind | input | what aoisearch said |\n|---|---|---|---|")
    for i, (kind, what, message) in enumerate(rows, 1):
        print(f"| {i} | {kind} | {what} | {message.replace('|', '/')} |")
    print(f"\n{len(rows)} inputs; {unhandled} unhandled or silently accepted.")
    return 1 if unhandled else 0


if __name__ == "__main__":
    sys.exit(main())
