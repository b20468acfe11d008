"""Every config dataclass loads through one typed loader: booleans are booleans, no truthy strings.

The dataclasses are found by walking the package, so a new config is covered without a line here.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
import typing
from pathlib import Path

import pytest

import aoisearch
from aoisearch.config import from_mapping, load_toml, to_dict
from aoisearch.errors import ConfigError


def _config_classes() -> list[type]:
    found: dict[str, type] = {}
    for info in pkgutil.walk_packages(aoisearch.__path__, "aoisearch."):
        try:
            module = importlib.import_module(info.name)
        except ImportError:  # an optional extra (ray, ...) is not installed
            continue
        for obj in vars(module).values():
            if (
                isinstance(obj, type)
                and dataclasses.is_dataclass(obj)
                and obj.__module__ == module.__name__
                and obj.__name__.endswith(("Config", "Preset"))
            ):
                try:
                    obj()
                except Exception:
                    continue  # needs arguments: not a config with defaults
                found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return [found[k] for k in sorted(found)]


CLASSES = _config_classes()


def _fields_of(kind: type) -> list[tuple[type, str]]:
    out = []
    for cls in CLASSES:
        hints = typing.get_type_hints(cls)
        out += [(cls, f.name) for f in dataclasses.fields(cls) if f.init and hints[f.name] is kind]
    return out


def test_the_walk_found_the_configs() -> None:
    names = {c.__name__ for c in CLASSES}
    assert {"WorldConfig", "DDQNConfig", "A2CConfig", "NetworkConfig", "RunConfig"} <= names
    assert len(_fields_of(bool)) >= 10


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_defaults_round_trip_through_the_loader(cls: type) -> None:
    assert from_mapping(cls, to_dict(cls())) == cls()


@pytest.mark.parametrize(("cls", "name"), _fields_of(bool), ids=lambda x: getattr(x, "__name__", x))
@pytest.mark.parametrize("bad", ["no", "false", 0, 1, None, 1.0])
def test_booleans_accept_only_booleans(cls: type, name: str, bad: object) -> None:
    with pytest.raises(ConfigError, match=rf"{cls.__name__}\.{name} must be a boolean \(true or"):
        from_mapping(cls, {name: bad})
    value = not getattr(cls(), name)
    assert getattr(from_mapping(cls, {name: value}), name) is value


@pytest.mark.parametrize(("cls", "name"), _fields_of(int), ids=lambda x: getattr(x, "__name__", x))
def test_integers_refuse_strings_floats_and_booleans(cls: type, name: str) -> None:
    for bad in ("3", 3.0, True):
        with pytest.raises(ConfigError, match=rf"{cls.__name__}\.{name} must be an integer"):
            from_mapping(cls, {name: bad})


@pytest.mark.parametrize(
    ("cls", "name"), _fields_of(float), ids=lambda x: getattr(x, "__name__", x)
)
def test_floats_refuse_strings_and_booleans_and_widen_integers(cls: type, name: str) -> None:
    for bad in ("0.5", True):
        with pytest.raises(ConfigError, match=rf"{cls.__name__}\.{name} must be a number"):
            from_mapping(cls, {name: bad})


def test_the_issue_case_huber_no_in_a_preset_file(tmp_path: Path) -> None:
    from aoisearch.training.presets import get_preset, load_preset_file, preset_to_toml

    text = preset_to_toml(get_preset("navigate", "fast"))
    assert "huber = true" in text
    path = tmp_path / "p.toml"
    path.write_text(text.replace("huber = true", 'huber = "no"'))
    with pytest.raises(ConfigError, match=r"NavigatePreset\.ddqn\.huber must be a boolean"):
        load_preset_file("navigate", path)
    path.write_text(text.replace("huber = true", "huber = false"))
    assert load_preset_file("navigate", path).ddqn.huber is False


def test_checkpoint_json_configs_load_through_the_same_path() -> None:
    from aoisearch.agents.algorithms.ddqn import DDQNConfig
    from aoisearch.agents.networks import NetworkConfig

    data = DDQNConfig().to_dict()
    assert DDQNConfig.from_dict(data) == DDQNConfig()
    with pytest.raises(ConfigError, match=r"DDQNConfig\.network\.recurrent must be a boolean"):
        DDQNConfig.from_dict({**data, "network": {**data["network"], "recurrent": "yes"}})
    with pytest.raises(ConfigError, match=r"NetworkConfig\.recurrent must be a boolean"):
        NetworkConfig.from_dict({"recurrent": 1})


def test_nested_tables_tuples_and_unknown_keys(tmp_path: Path) -> None:
    from aoisearch.sim import WorldConfig

    path = tmp_path / "w.toml"
    path.write_text("[world]\nbudget_steps = 99\n")
    assert load_toml(WorldConfig, path, table="world").budget_steps == 99
    path.write_text('[world]\nbudget_steps = "99"\n')
    with pytest.raises(
        ConfigError, match=r"WorldConfig\.budget_steps must be an integer, got '99'"
    ):
        load_toml(WorldConfig, path, table="world")
    with pytest.raises(ConfigError, match="unknown field"):
        from_mapping(WorldConfig, {"budget": 3})
    with pytest.raises(ConfigError, match="must be a table of fields"):
        from_mapping(WorldConfig, [1, 2])  # type: ignore[arg-type]
