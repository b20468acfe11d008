"""One protocol for everything that flies a mission, the classical baselines and an oracle.

Example:
    >>> from aoisearch.policies import make_policy, policy_names
    >>> policy = make_policy("lawnmower", side_overlap=1)
    >>> world.reset(seeds); policy.reset(world)
    >>> while not world.done.all():
    ...     world.step(policy.act(world))

Methods are registered from :data:`BUILTIN_POLICIES` in a loop; a later method (the learned
adaptive controller, curiosity, RDE) adds one row there, or calls :func:`register_policy`.
"""

from __future__ import annotations

from aoisearch.policies.base import (
    Policy,
    PolicyFactory,
    check_policy_names,
    make_policy,
    policy_names,
    register_policy,
)
from aoisearch.policies.framework import Phase, RegionController

# name -> "module:factory" (imported on first use, so heavy methods cost nothing until used)
BUILTIN_POLICIES: dict[str, str] = {
    "sweep": "aoisearch.policies.coverage:make_sweep",
    "lawnmower": "aoisearch.policies.coverage:make_lawnmower",
    "random": "aoisearch.policies.random_policy:make_random",
    "frontier": "aoisearch.policies.frontier:make_frontier",
    "greedy": "aoisearch.policies.greedy:make_greedy",
    "oracle": "aoisearch.policies.oracle:make_oracle",
    "viewplan": "aoisearch.policies.viewplan:make_viewplan",
    "viewplan-local": "aoisearch.policies.viewplan:make_viewplan_local",
    "viewpolicy": "aoisearch.policies.viewpolicy:make_viewpolicy",
    "frontier-nearest": "aoisearch.policies.frontier:make_frontier_nearest",
    "curiosity": "aoisearch.policies.curiosity:make_curiosity",
    "rde": "aoisearch.policies.rde:make_rde",
    "adaptive": "aoisearch.policies.adaptive:make_adaptive",
    "adaptive-paper": "aoisearch.policies.adaptive:make_adaptive_paper",
    "adaptive-no-V": "aoisearch.policies.adaptive:make_adaptive_no_v",
    "adaptive-binary-V": "aoisearch.policies.adaptive:make_adaptive_binary_v",
    "adaptive-no-m": "aoisearch.policies.adaptive:make_adaptive_no_m",
    "adaptive-no-LSTM": "aoisearch.policies.adaptive:make_adaptive_no_lstm",
}

for _name, _factory in BUILTIN_POLICIES.items():
    register_policy(_name, _factory, replace=True)

__all__ = [
    "BUILTIN_POLICIES",
    "Phase",
    "Policy",
    "PolicyFactory",
    "RegionController",
    "check_policy_names",
    "make_policy",
    "policy_names",
    "register_policy",
]
