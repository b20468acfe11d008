"""The belief on TEST maps: log-loss and AUROC near the imaged area vs greedy's local mean, and a
picture (truth / what the drone knows / belief).

States: missions of greedy, viewplan-local and lawnmower over the test maps (the 20 ``paper`` maps
of seed 0, the 5 ``mining`` windows), 2 seeds each, photographed at 4 log-uniform steps in
[100, 5000]. Scores: the unimaged cells within 15 cells (3 footprints) of the imaged area; label
truth > 0.5 for AUROC, the truth in [0, 1] for the log-loss.

Run: ``python scripts/belief_report.py [--out runs/belief_test] [--picture docs/img/belief.png]``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/belief_test")
    parser.add_argument("--picture", default="docs/img/belief.png")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import torch

    from aoisearch.agents.belief import WEIGHTS_STEM, cell_logits, load_belief, net_features
    from aoisearch.policies.learned import weights_dir
    from aoisearch.scenario import load_maps
    from aoisearch.training.belief_data import QUANT, collect
    from aoisearch.training.belief_train import evaluate_belief, local_estimate

    torch.set_num_threads(1)
    net, _ = load_belief(weights_dir() / WEIGHTS_STEM)
    methods = ("greedy", "viewplan-local", "lawnmower")
    results, shown = {}, {}
    for family in ("paper", "mining"):
        maps = load_maps(family)
        samples = collect(maps, methods, num_seeds=2, snapshots=4, min_step=100, max_steps=5000,
                          seed=99)  # fmt: skip
        results[family] = evaluate_belief(net, samples) | {"states": len(samples)}
        print(family, json.dumps(results[family]), flush=True)
        k = int(np.argmin(np.abs(samples.step - 1500) + 10_000 * (samples.method != 0)))
        shown[family] = (samples, k)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "belief_test.json").write_text(json.dumps(results, indent=2) + "\n")
    fig, axes = plt.subplots(2, 4, figsize=(13, 6.6))
    for row, (family, (samples, k)) in enumerate(shown.items()):
        seen = samples.seen[k : k + 1]
        known = samples.known[k : k + 1].astype(np.float32) / QUANT
        with torch.inference_mode():
            prob = torch.sigmoid(cell_logits(net, net_features(net, seen, known), *seen.shape[1:]))
        local = local_estimate(samples, np.array([k]))[0]
        panels = [
            (samples.truth[k] / QUANT, "truth (label only)"),
            (np.where(seen[0], known[0], np.nan), f"known after {samples.step[k]:,} steps"),
            (np.where(seen[0], np.nan, prob[0].numpy()), "belief on unimaged cells"),
            (np.where(seen[0], np.nan, local), "greedy's local mean"),
        ]
        for ax, (img, title) in zip(axes[row], panels, strict=True):
            ax.imshow(img, vmin=0, vmax=1, cmap="magma")
            ax.set_title(f"{family}: {title}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    Path(args.picture).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.picture, dpi=80)
    print("wrote", args.picture)


if __name__ == "__main__":
    main()
