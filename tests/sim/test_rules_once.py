"""The flight rules live in sim/ only: no other module re-derives the allowed area or the travel.

Where a drone may stand, the action mask and shortest paths are :mod:`aoisearch.sim.flight` and
:mod:`aoisearch.sim.paths` (BRIEF §6, "The world owns the flight rules"). This test reads the
package's source and fails when a copy of the old rules comes back outside ``sim/``.
"""

from __future__ import annotations

import re
from pathlib import Path

import aoisearch

PACKAGE = Path(aoisearch.__file__).parent

# The allowed area's bounds as the 13 modules used to type them, and Manhattan travel to the drone.
FORBIDDEN = {
    "allowed-area bound": re.compile(r"\b(height|width|H|W|size)\s*-\s*1\s*-\s*s\b"),
    "allowed-area slice": re.compile(r"\bs\s*:\s*\w+(\.\w+)*\s*-\s*s\b"),
    "chained bound check": re.compile(r"\bs\s*<=\s*\w+\s*<="),
    "range over the allowed area": re.compile(r"range\(\s*s\s*,\s*\w+\s*-\s*s\s*\)"),
    "Manhattan travel to the drone": re.compile(
        r"np\.abs\([^()]*\bpos\b[^()]*\)(\.sum\(axis=-1\)|\s*\+\s*np\.abs)"
    ),
}


def _offences() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "sim":
            continue
        for number, line in enumerate(path.read_text().splitlines(), start=1):
            for name, pattern in FORBIDDEN.items():
                if pattern.search(line):
                    found.append(f"{rel}:{number}: {name}: {line.strip()}")
    return found


def test_no_module_outside_sim_re_derives_the_flight_rules() -> None:
    offences = _offences()
    assert not offences, (
        "call aoisearch.sim.flight / World.action_mask / World.is_flyable / World.travel / "
        "World.step_towards instead of re-deriving them:\n" + "\n".join(offences)
    )


def test_the_patterns_catch_the_old_rules() -> None:
    old = [
        "if not (s <= r <= height - 1 - s and s <= c <= width - 1 - s):",
        "allowed[s : w.height - s, s : w.width - s] = True",
        "for r in range(s, height - s):",
        "travel = np.abs(rows - pos[0]) + np.abs(cols - pos[1])",
        "travel = np.abs(cells - pos[:, None, :]).sum(axis=-1)",
    ]
    for line in old:
        assert any(p.search(line) for p in FORBIDDEN.values()), line
