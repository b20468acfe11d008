"""The harness with return-to-home: every method lands, the report counts landings and failures."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from aoisearch.experiments import EvalConfig, build_report, evaluate, save_results
from aoisearch.experiments.metrics import landing_summary
from aoisearch.experiments.runner import plan_units
from aoisearch.experiments.store import UnitStore, fingerprint
from aoisearch.experiments.units import run_unit
from aoisearch.scenario import AoiMap, save_map
from aoisearch.sim import WorldConfig
from aoisearch.testing import random_map

METHODS = ("sweep", "lawnmower", "frontier", "greedy", "oracle", "rde")


def _maps():
    maps = []
    for seed in (31, 32):
        base = random_map(30, 30, seed)
        nofly = np.zeros((30, 30), bool)
        nofly[12:18, 8:20] = True
        maps.append(AoiMap(base.truth, base.detector, nofly=nofly))
    return maps


def _config(on: bool, **kw) -> EvalConfig:
    world = WorldConfig(
        budget_steps=300, start_low=2, start_high=8, return_home=on, reserve_steps=7 if on else 0
    )
    return EvalConfig(
        methods=METHODS, num_seeds=2, budget_steps=300, batch_size=4, num_workers=1, world=world,
        **kw,
    )  # fmt: skip


@pytest.fixture(scope="module")
def results():
    maps = _maps()
    return {on: evaluate(_config(on), maps, progress=False) for on in (False, True)}


def test_every_method_lands_home_and_the_summary_says_so(results) -> None:
    on = results[True].summary["methods"]
    for name in METHODS:
        home = on[name]["return_home"]
        assert home["landed"] == 4 and home["failed"] == 0 and home["landed_share"] == 1.0
        assert home["reserve_steps"] == 7
        assert home["budget_left"]["mean"] >= 7
        assert home["steps_flown"]["mean"] + home["budget_left"]["mean"] == 300
        # the AoI is measured at landing: the curve holds still after it
        aoi = results[True].curves[name]["aoi_coverage"]
        last = int(300 - home["budget_left"]["mean"])
        assert np.all(aoi[:, last:] == aoi[:, [-1]])
    off = results[False].summary["methods"]
    assert all("return_home" not in info for info in off.values())


def test_failures_are_counted() -> None:
    entry = landing_summary(np.array([True, False, True]), np.array([90, 100, 95]), 100, 4)
    assert entry["landed"] == 2 and entry["failed"] == 1
    assert entry["budget_left"]["mean"] == pytest.approx(5.0)


def test_the_report_shows_the_landings(results, tmp_path) -> None:
    save_results(results[True], tmp_path)
    text = build_report(tmp_path).read_text()
    assert "## Return to home (reserve 7 steps)" in text
    assert "| greedy | 4 |" in text and "| 100 % | 0 |" in text
    off = tmp_path / "off"
    save_results(results[False], off)
    assert "Return to home" not in build_report(off).read_text()


def test_a_kept_unit_keeps_its_landings(tmp_path) -> None:
    maps = _maps()
    config = _config(True)
    unit = plan_units(config, maps, single_thread=False)[0]
    store = UnitStore(tmp_path, fingerprint(config, maps), resume=False)
    result = run_unit(unit)
    store.save(result)
    kept = store.load(unit)
    assert kept is not None and kept.landed is not None and kept.steps_flown is not None
    assert kept.landed.all() and np.array_equal(kept.steps_flown, result.steps_flown)


def test_a_map_home_reaches_the_world_through_the_harness() -> None:
    base = random_map(30, 30, 5)
    maps = [AoiMap(base.truth, base.detector, meta={"home": [20, 20]})]
    config = EvalConfig(
        methods=("lawnmower",), num_seeds=1, budget_steps=200, num_workers=1,
        world=WorldConfig(budget_steps=200, start_low=2, start_high=8, return_home=True),
    )  # fmt: skip
    unit = plan_units(config, maps, single_thread=False)[0]
    assert unit.maps[0].home == (20, 20)
    assert run_unit(unit).landed.all()


def _cli(monkeypatch, capsys, *args: str) -> tuple[int, str, str]:
    from aoisearch.cli import main

    monkeypatch.setattr(sys, "argv", ["aoisearch", *args])
    code = 0
    try:
        main()
    except SystemExit as exc:
        code = int(exc.code or 0)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_return_home(tmp_path, monkeypatch, capsys) -> None:
    folder = tmp_path / "maps"
    save_map(folder / "m.npz", _maps()[0])
    out = tmp_path / "run"
    code, stdout, _ = _cli(
        monkeypatch, capsys, "evaluate", "--maps", str(folder), "--methods", "lawnmower,greedy",
        "--seeds", "2", "--steps", "200", "--out", str(out), "--workers", "1", "--no-report",
        "--return-home", "--reserve", "9",
    )  # fmt: skip
    assert code == 0, stdout
    assert "landed 2, failed 0" in stdout


def test_the_budget_tables_count_the_landings(tmp_path, monkeypatch, capsys) -> None:
    folder = tmp_path / "maps"
    save_map(folder / "m.npz", _maps()[0])
    out = tmp_path / "run"
    code, stdout, _ = _cli(
        monkeypatch, capsys, "evaluate", "--maps", str(folder), "--methods", "greedy",
        "--seeds", "2", "--steps", "150,90", "--out", str(out), "--workers", "1", "--no-report",
        "--return-home", "--reserve", "3",
    )  # fmt: skip
    assert code == 0, stdout
    text = (out / "budgets.md").read_text()
    assert text.count("(return to home: AoI at landing)") == 2
    assert text.count("| 2 | 0 |") == 2  # landed 2, failed 0 at each budget


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--reserve", "5"), "--reserve 5 needs --return-home"),
        (("--return-home", "--reserve", "-1"), "reserve_steps = -1 is out of range"),
        (
            ("--return-home", "--reserve", "300", "--steps", "300"),
            "WorldConfig.reserve_steps = 300 is out of range; allowed [0, 299]",
        ),
    ],
)
def test_cli_refuses_a_bad_reserve(args, message, tmp_path, monkeypatch, capsys) -> None:
    code, _, err = _cli(monkeypatch, capsys, "evaluate", "--out", str(tmp_path), *args)
    assert code == 2
    assert message in err


def test_evaluate_help_lists_the_nofly_preset_and_return_home(monkeypatch, capsys) -> None:
    code, stdout, _ = _cli(monkeypatch, capsys, "evaluate", "--help")
    assert code == 0
    assert "nofly" in stdout and "--return-home" in stdout and "--reserve" in stdout
