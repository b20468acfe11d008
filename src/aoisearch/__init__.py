"""aoisearch: drones searching unknown areas for areas of interest.

Importing the package registers the Gymnasium environments (``aoisearch/Navigate-v1``,
``aoisearch/Exploit-v1``, ``aoisearch/Mission-v1``).
"""

from __future__ import annotations

import importlib.util

__version__ = "0.1.0"

# The environments register themselves on import; sim/ and scenario/ never need gymnasium.
if importlib.util.find_spec("aoisearch.envs.registration") is not None:
    importlib.import_module("aoisearch.envs.registration")
