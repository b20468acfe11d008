"""The policy protocol and the registry of methods."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.policies import (
    BUILTIN_POLICIES,
    Policy,
    check_policy_names,
    make_policy,
    policy_names,
    register_policy,
)
from aoisearch.policies import base as policy_base
from aoisearch.sim import Action, World

BASELINES = ("sweep", "lawnmower", "random", "frontier", "greedy", "oracle")


def test_every_builtin_is_registered_and_the_baselines_implement_the_protocol() -> None:
    assert set(BUILTIN_POLICIES) <= set(policy_names())
    assert policy_names()[:6] == BASELINES
    for name in BASELINES:  # (learned methods need their weights to build)
        policy = make_policy(name)
        assert isinstance(policy, Policy)
        assert policy.name == name
        assert policy.uses_ground_truth is (name == "oracle")


def test_unknown_method_is_refused_with_the_allowed_names() -> None:
    with pytest.raises(ConfigError, match=r"unknown method\(s\) 'zigzag'; choose from sweep, "):
        make_policy("zigzag")
    with pytest.raises(ConfigError, match="listed twice: sweep"):
        check_policy_names(("sweep", "sweep"))
    with pytest.raises(ConfigError, match="non-empty"):
        check_policy_names(())
    assert check_policy_names("sweep, oracle") == ("sweep", "oracle")


@pytest.mark.parametrize(
    ("name", "options", "message"),
    [
        ("lawnmower", {"overlap": 1}, "unknown field"),
        ("lawnmower", {"side_overlap": -1}, r"side_overlap = -1 is out of range"),
        ("greedy", {"replan_every": 0}, "replan_every"),
        ("greedy", {"prior": 2.0}, "prior"),
        ("sweep", {"spacing": 2}, "sweep takes no options"),
        ("random", {"handover": {"check_every": 0}}, "check_every"),
        ("oracle", {"aoi_min": 1.0}, "aoi_min"),
    ],
)
def test_bad_options_are_refused_by_name(name, options, message) -> None:
    with pytest.raises(ConfigError, match=message):
        make_policy(name, **options)


def test_options_reach_the_policy() -> None:
    policy = make_policy("random", handover={"navigate_max_steps": 7}, seed=3)
    assert policy.handover.navigate_max_steps == 7


class _Hover:
    name = "hover"
    uses_ground_truth = False

    def reset(self, world: World) -> None:
        pass

    def act(self, world: World) -> np.ndarray:
        return np.full(world.num_missions, int(Action.HOVER), dtype=np.int64)


def test_register_a_new_method(monkeypatch) -> None:
    monkeypatch.setattr(policy_base, "_REGISTRY", dict(policy_base._REGISTRY))
    register_policy("hover", lambda **options: _Hover())
    assert "hover" in policy_names()
    assert isinstance(make_policy("hover"), Policy)
    with pytest.raises(ConfigError, match="already registered"):
        register_policy("hover", lambda **options: _Hover())
    with pytest.raises(ConfigError, match="a letter then letters"):
        register_policy("not a name", lambda **options: _Hover())
    register_policy("hover-v2", lambda **options: _Hover())  # hyphens are allowed
    # a lazy "module:attribute" factory is imported on first use
    register_policy("lazy_sweep", "aoisearch.policies.coverage:make_sweep")
    assert make_policy("lazy_sweep").name == "sweep"
