"""Result files get the mode an ordinary ``open()`` gives (0644 under umask 022), atomically."""

from __future__ import annotations

import os
import stat
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from aoisearch.errors import ConfigError


@pytest.fixture(params=[0o022, 0o027])
def umask(request: pytest.FixtureRequest) -> Iterator[int]:
    old = os.umask(request.param)
    try:
        yield request.param
    finally:
        os.umask(old)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_every_result_writer_respects_the_umask(tmp_path: Path, umask: int) -> None:
    from aoisearch.agents.checkpoint import save_checkpoint
    from aoisearch.experiments import EvalConfig, build_report, evaluate, save_results
    from aoisearch.field import GeoReference, plan_from_path, write_plan
    from aoisearch.scenario import generate_maps, get_preset
    from aoisearch.scenario.io import save_map

    want = 0o666 & ~umask
    written: list[Path] = []
    m = generate_maps(get_preset("sparse"), 1, seed=1)[0]
    save_map(tmp_path / "m.npz", m)
    written.append(tmp_path / "m.npz")
    result = evaluate(
        EvalConfig(
            methods=("lawnmower",), maps=str(tmp_path), num_seeds=1, budget_steps=30,
            backend="local", num_workers=1,
        )
    )  # fmt: skip
    out = tmp_path / "eval"
    written += list(save_results(result, out))
    written.append(build_report(out))
    geo = GeoReference(origin_lat=-3.0, origin_lon=-60.0, cell_m=2.0)
    plan = plan_from_path(np.array([[2, 2], [2, 6], [6, 6]]), geo, 10.0)
    written += write_plan(tmp_path / "mission.plan", plan)
    import torch

    save_checkpoint(
        tmp_path / "w",
        {"x": torch.zeros(2)},
        {"task": "t", "step": 1, "network": {}, "state_size": 1, "map_side": 1, "num_actions": 5},
    )
    written += [tmp_path / "w.safetensors", tmp_path / "w.json"]
    for path in written:
        assert mode(path) == want, (path.name, oct(mode(path)))
    from aoisearch.fileio import atomic_write_text

    assert mode(atomic_write_text(tmp_path / "note.txt", "x")) == want
    assert not [p for p in tmp_path.rglob(".*") if p.is_file()], "temporary files were left"


def test_out_that_is_a_file_or_under_a_file_is_refused(tmp_path: Path) -> None:
    from aoisearch.fileio import check_out_dir, check_out_file

    afile = tmp_path / "taken"
    afile.write_text("x")
    with pytest.raises(ConfigError, match="is an existing file; give a folder"):
        check_out_dir(afile)
    with pytest.raises(ConfigError, match="is an existing file, not a folder"):
        check_out_dir(afile / "sub" / "deeper")
    with pytest.raises(ConfigError, match="is a folder; give a file name"):
        check_out_file(tmp_path)
    with pytest.raises(ConfigError, match="is an existing file, not a folder"):
        check_out_file(afile / "x.png")
    assert check_out_dir(tmp_path / "new" / "run") == tmp_path / "new" / "run"
    assert not (tmp_path / "new").exists(), "the check must not create anything"


@pytest.mark.skipif(not Path("/proc/self").exists(), reason="needs /proc")
def test_unwritable_out_is_refused() -> None:
    from aoisearch.fileio import check_out_dir

    # /proc is not writable, even for root (os.access would say yes to root)
    with pytest.raises(ConfigError, match="is not writable"):
        check_out_dir("/proc/aoisearch-run")
