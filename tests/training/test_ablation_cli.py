"""``aoisearch train ... --ablation``: each Table II variant switches exactly its own setting."""

from __future__ import annotations

import pytest

from aoisearch.cli.train import ABLATION_VARIANTS, _with_ablation
from aoisearch.errors import ConfigError
from aoisearch.training.presets import get_preset, load_preset_file

SWITCHES = {"no_V": "no_visits", "binary_V": "binary_visits", "no_m": "no_ego_map"}


@pytest.mark.parametrize("task", ["navigate", "exploit"])
@pytest.mark.parametrize("variant", ABLATION_VARIANTS)
def test_each_ablation_changes_only_its_switch(task, variant) -> None:
    base = get_preset(task, "fast")
    changed = _with_ablation(base, variant)
    algo = "ddqn" if task == "navigate" else "a2c"
    recurrent = getattr(changed, algo).network.recurrent
    assert recurrent is (variant != "no_LSTM")
    for name in ("no_visits", "binary_visits", "no_ego_map"):
        assert getattr(changed.env.ablation, name) is (SWITCHES.get(variant) == name)
    assert changed.run == base.run


def test_an_unknown_ablation_names_the_allowed_ones() -> None:
    with pytest.raises(ConfigError, match="no_V, binary_V, no_m, no_LSTM"):
        _with_ablation(get_preset("navigate", "fast"), "no_X")


@pytest.mark.parametrize("task", ["navigate", "exploit"])
def test_the_shipped_configuration_file_matches_the_shipped_weights(task) -> None:
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    preset = load_preset_file(task, root / "configs" / "agents" / f"{task}_shipped.toml")
    meta = json.loads((root / "weights" / f"{task}.json").read_text())
    assert preset.run.steps == meta["run"]["steps"]
    algo = "ddqn" if task == "navigate" else "a2c"
    assert getattr(preset, algo).to_dict() == meta["config"]
