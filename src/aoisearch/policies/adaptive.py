"""The paper's adaptive exploration method: selector -> pi_n -> pi_r, with the trained networks.

The :class:`~aoisearch.policies.framework.RegionController` runs the hand-over (paper §IV, the
rules of :mod:`aoisearch.sim.handover`); its two slots hold the trained recurrent double-DQN
navigator and the recurrent A2C exploiter (:class:`aoisearch.policies.learned.LearnedSubPolicy`),
each keeping one recurrent state per mission, batched over the whole world.

Methods registered here:

- ``adaptive`` — the shipped weights ``weights/navigate.*`` and ``weights/exploit.*``, with the
  region selector measuring a region's coverage alpha_i as its *imaged* fraction (our change: the
  authors' flown fraction saturates at about 0.2 for a region imaged completely by footprint-spaced
  flight, so their selector keeps returning to exhausted regions), over a finer 5 x 5 region
  grid (:data:`TUNED_REGIONS`; the paper leaves the region size a hyper-parameter), and ending a
  mission whose AoI detections have stalled for 3000 steps (:data:`TUNED_STOP_WINDOW`);
- ``adaptive-paper`` — the same networks with the authors' controller exactly (3 x 3 regions,
  alpha_i = flown fraction, beta_i = AoI cells seen per flown cell, flying to the end);
- ``adaptive-no-V``, ``adaptive-binary-V``, ``adaptive-no-m``, ``adaptive-no-LSTM`` — the paper's
  ablations (Table II), each from ``weights/ablations/<variant>/{navigate,exploit}.*``, trained
  with the same budget as the full model.

Torch is imported only when one of them is built.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from aoisearch.config import check_choice, check_int
from aoisearch.errors import ConfigError
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.framework import RegionController
from aoisearch.sim import HandoverConfig, SelectorConfig

ABLATIONS = ("full", "no_V", "binary_V", "no_m", "no_LSTM")
"""The variants of Table II ('full' is the complete model)."""
TUNED_SELECTOR = SelectorConfig(coverage_measure="imaged")
"""The authors' weights with alpha_i measured as the imaged fraction of the region."""
TUNED_REGIONS = (5, 5)
"""Our region grid: 5 x 5 regions of 36 x 36 cells instead of the authors' 3 x 3 of 60 x 60."""
TUNED_STOP_WINDOW = 3000
"""Our stall rule: a mission that detected fewer than 0.2 % new AoI cells in 3000 steps ends."""


@dataclass(frozen=True, kw_only=True)
class AdaptiveConfig:
    """Options of the adaptive controller."""

    variant: str = "full"
    """Which trained model: 'full' or one of the paper's ablations."""
    weights: str | None = None
    """Folder holding navigate.* and exploit.* (None: the shipped weights of the variant)."""
    handover: HandoverConfig = field(default_factory=HandoverConfig)
    """kappa_1, kappa_2 and the exploitation limits."""
    selector: SelectorConfig = field(default_factory=lambda: TUNED_SELECTOR)
    """Weights and measures of the region selector (paper Eq. 5); default :data:`TUNED_SELECTOR`."""
    sample_exploit: bool | None = None
    """Sample pi_r's actions (True) or take the argmax (False); None: the checkpoint's choice."""
    region_rows: int | None = TUNED_REGIONS[0]
    """Rows of the controller's region grid (None: the world's, 3 by default)."""
    region_cols: int | None = TUNED_REGIONS[1]
    """Columns of the controller's region grid (None: the world's)."""

    stop_window: int | None = TUNED_STOP_WINDOW
    """End a mission once its AoI detections stall over this many steps (None: never)."""
    stop_min_gain: float = 0.002
    """The stall rule's threshold: new detections in the window / all detections so far."""

    def __post_init__(self) -> None:
        check_choice("AdaptiveConfig", "variant", self.variant, ABLATIONS)
        if (self.region_rows is None) != (self.region_cols is None):
            raise ConfigError(
                "AdaptiveConfig.region_rows and region_cols must both be set or both be None; "
                f"got {self.region_rows} and {self.region_cols}"
            )
        for name in ("region_rows", "region_cols"):
            value = getattr(self, name)
            if value is not None:
                check_int("AdaptiveConfig", name, value, 1, 1000)

    @property
    def regions(self) -> tuple[int, int] | None:
        """(rows, cols) of the region grid, or None for the world's."""
        if self.region_rows is None or self.region_cols is None:
            return None
        return (self.region_rows, self.region_cols)


def variant_weights(variant: str) -> Path:
    """The folder of a variant's shipped weights."""
    from aoisearch.policies.learned import weights_dir

    return weights_dir() if variant == "full" else weights_dir() / "ablations" / variant


def make_adaptive(**options: object) -> Policy:
    """The adaptive controller; options: :class:`AdaptiveConfig` fields."""
    from aoisearch.policies.learned import load_default_exploiter, load_default_navigator

    config = from_options(AdaptiveConfig, options)
    folder = Path(config.weights) if config.weights is not None else variant_weights(config.variant)
    navigator = load_default_navigator(folder / "navigate")
    greedy = None if config.sample_exploit is None else not config.sample_exploit
    exploiter = load_default_exploiter(folder / "exploit", greedy=greedy)
    name = (
        "adaptive" if config.variant == "full" else f"adaptive-{config.variant.replace('_', '-')}"
    )
    return RegionController(
        navigator, exploiter, handover=config.handover, selector=config.selector, name=name,
        regions=config.regions, stop_window=config.stop_window,
        stop_min_gain=config.stop_min_gain,
    )  # fmt: skip


def _variant_factory(variant: str) -> Callable[..., Policy]:
    def make(**options: object) -> Policy:
        return make_adaptive(variant=variant, **options)

    return make


def make_adaptive_paper(**options: object) -> Policy:
    """The adaptive controller with the authors' selector exactly (alpha_i = flown fraction)."""
    authors = {"selector": SelectorConfig(), "region_rows": None, "region_cols": None}
    options = {**authors, "stop_window": None, **options}
    policy = make_adaptive(**options)
    policy.name = "adaptive-paper"
    return policy


make_adaptive_no_v = _variant_factory("no_V")
make_adaptive_binary_v = _variant_factory("binary_V")
make_adaptive_no_m = _variant_factory("no_m")
make_adaptive_no_lstm = _variant_factory("no_LSTM")
