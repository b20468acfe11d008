"""``aoisearch evaluate``: interrupts keep the finished units, --resume flies only the rest; --out
is checked before any mission; maps without AoI are left out of the AoI metrics; the budget flown
is what summary.json records."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from aoisearch.cli import app
from aoisearch.errors import ConfigError
from aoisearch.experiments import EvalConfig, evaluate
from aoisearch.experiments.results import load_curves, load_summary
from aoisearch.scenario import AoiMap, generate_maps, get_preset, save_map

AOISEARCH = str(Path(sys.executable).parent / "aoisearch")
runner = CliRunner()


@pytest.fixture(scope="module")
def maps_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("maps")
    preset = get_preset("sparse")
    small = type(preset)(**{**preset.__dict__, "height": 40, "width": 40, "num_objects": 3})
    for i, m in enumerate(generate_maps(small, 4, seed=3)):
        save_map(folder / f"m{i}.npz", m)
    return folder


def _args(maps: Path, out: Path, *extra: str) -> list[str]:
    return ["evaluate", "--maps", str(maps), "--methods", "lawnmower,random", "--seeds", "4",
            "--steps", "1500", "--batch", "1", "--no-report", "--out", str(out),
            *extra]  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize(("sig", "workers"), [(signal.SIGINT, "2"), (signal.SIGTERM, "1")])
def test_an_interrupt_keeps_finished_units_and_resume_flies_the_rest(
    tmp_path: Path, maps_dir: Path, sig: signal.Signals, workers: str
) -> None:
    out = tmp_path / "eval"
    cmd = [AOISEARCH, *_args(maps_dir, out, "--workers", workers)]
    # its own process group, as a terminal's Ctrl-C reaches the parent and its workers together
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.time() + 120
    # "[!.]": a unit being written is a hidden temporary ".NAME.XXXX.tmp.npz" (fileio.atomic_write)
    while time.time() < deadline and len(list((out / "units").glob("[!.]*.npz"))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, sig) if sig == signal.SIGINT else proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert "interrupted after " in err and " of 32 units" in err and "--resume" in err
    done = int(err.split("interrupted after ")[1].split(" ")[0])
    assert 2 <= done < 32
    assert len(list((out / "units").glob("[!.]*.npz"))) == done
    resumed = subprocess.run([AOISEARCH, *_args(maps_dir, out, "--resume")], capture_output=True,
                             text=True, check=True)  # fmt: skip
    assert f"resuming: {done} of 32 units already done, flying {32 - done}" in resumed.stdout
    assert not (out / "units").exists()
    full = tmp_path / "full"
    runner.invoke(app, _args(maps_dir, full, "--workers", "1"), catch_exceptions=False)
    a, b = load_curves(out), load_curves(full)
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_resume_of_another_evaluation_is_refused(tmp_path: Path, maps_dir: Path) -> None:
    config = EvalConfig(methods=("lawnmower",), maps=str(maps_dir), num_seeds=1, budget_steps=50)
    from aoisearch.experiments.store import UnitStore, fingerprint
    from aoisearch.scenario import load_maps

    UnitStore(tmp_path, fingerprint(config, load_maps(maps_dir)), resume=False)
    other = EvalConfig(methods=("lawnmower",), maps=str(maps_dir), num_seeds=2, budget_steps=50)
    with pytest.raises(ConfigError, match=r"cannot --resume: .* holds units of another evaluation"):
        evaluate(other, out=tmp_path, resume=True, progress=False)


@pytest.mark.parametrize(
    "command",
    [
        ["evaluate", "--maps", "sparse", "--count", "1", "--seeds", "1", "--steps", "50"],
        ["scenario", "generate", "--preset", "sparse", "--count", "1"],
        ["train", "exploit", "--steps", "64"],
        ["demo", "--count", "1", "--seeds", "1", "--steps", "50"],
        ["reproduce", "--steps", "50", "--scale", "0.2"],
    ],
)
def test_an_out_that_is_a_file_is_refused_before_any_work(tmp_path: Path, command: list) -> None:
    taken = tmp_path / "taken"
    taken.write_text("precious")
    t0 = time.perf_counter()
    result = runner.invoke(app, [*command, "--out", str(taken)])
    assert result.exit_code != 0
    assert isinstance(result.exception, ConfigError), result.output
    assert "is an existing file" in str(result.exception)
    assert time.perf_counter() - t0 < 5.0 and taken.read_text() == "precious"


def test_maps_without_aoi_are_named_and_left_out_of_the_aoi_metrics(
    tmp_path: Path, maps_dir: Path
) -> None:
    folder = tmp_path / "maps"
    folder.mkdir()
    for name in ("m0.npz", "m1.npz"):
        (folder / name).write_bytes((maps_dir / name).read_bytes())
    zero = np.zeros((40, 40), np.float32)
    save_map(folder / "z_empty.npz", AoiMap(truth=zero, detector=zero, meta={"name": "empty"}))
    out = tmp_path / "eval"
    args = ["evaluate", "--maps", str(folder), "--methods", "lawnmower", "--seeds", "2",
            "--steps", "300", "--workers", "1", "--out", str(out)]  # fmt: skip
    with pytest.warns(UserWarning, match=r"1 of 3 maps hold no AoI \(empty\)"):
        result = runner.invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    summary = load_summary(out)
    assert summary["maps_without_aoi"] == ["empty"]
    info = summary["methods"]["lawnmower"]
    assert info["n"] == 6 and info["n_aoi"] == 4
    with_aoi = EvalConfig(methods=("lawnmower",), maps=str(maps_dir), num_maps=2, num_seeds=2,
                          budget_steps=300, num_workers=1)  # fmt: skip
    expected = evaluate(with_aoi, progress=False).summary["methods"]["lawnmower"]
    assert info["aoi_coverage"] == expected["aoi_coverage"]
    report = (out / "report.md").read_text()
    assert "**1 map(s) hold no AoI** (`empty`): their 2 missions" in report
    only_empty = tmp_path / "only"
    only_empty.mkdir()
    (only_empty / "z.npz").write_bytes((folder / "z_empty.npz").read_bytes())
    refused = runner.invoke(app, ["evaluate", "--maps", str(only_empty), "--out", str(out)])
    assert isinstance(refused.exception, ConfigError)
    assert "holds any AoI" in str(refused.exception)


def test_summary_records_the_budget_actually_flown(tmp_path: Path, maps_dir: Path) -> None:
    config = EvalConfig(methods=("lawnmower",), maps=str(maps_dir), num_seeds=1,
                        budget_steps=150, num_workers=1)  # fmt: skip
    summary = evaluate(config, progress=False).summary
    assert summary["steps"] == 150
    assert summary["config"]["world"]["budget_steps"] == 150
    assert summary["config"]["budget_steps"] == 150
    json.dumps(summary)
