"""Wall time to train the ``viewplan`` belief network from scratch (issue target: 30 minutes).

Runs ``aoisearch train belief`` (in-process, the shipped weights' config: see
``weights/belief.json``; where the shipped weights kept an earlier U-Net (``init_trunk``), that
U-Net is trained here too) into a fresh folder: flying the truth-blind methods for the training and
validation states, then the epochs. Prints the wall and CPU seconds (the machine may be shared:
CPU time does not grow with the load), the data and training seconds and the validation
log-loss / AUROC beside greedy's local mean; writes ``benchmarks/results/belief_train_time.json``
stamped with the git revision and the load average (the machine may be shared).

Run: ``.venv/bin/python benchmarks/belief_train_time.py [--out runs/belief_bench]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

from _common import revision, write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/belief_bench", help="run folder (replaced)")
    parser.add_argument("--epochs", type=int, default=None, help="default: the shipped run's")
    parser.add_argument(
        "--config", default=None, help="a belief JSON whose config to time (default: the shipped)"
    )
    args = parser.parse_args()
    from aoisearch.agents.belief import WEIGHTS_STEM, load_belief
    from aoisearch.policies.learned import weights_dir
    from aoisearch.training.belief_train import BeliefTrainConfig, train_belief

    if args.config is not None:
        doc = json.loads(Path(args.config).read_text())
    else:
        _, doc = load_belief(weights_dir() / WEIGHTS_STEM)
    config = dict(doc["config"])
    config["network"] = dict(config["network"])
    # from scratch: a run that kept given weights' U-Net (init_trunk) trains it here too
    config["init_trunk"] = None
    if args.epochs is not None:
        config["epochs"] = args.epochs
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    start, cpu_start = time.perf_counter(), time.process_time()
    record = train_belief(BeliefTrainConfig(**config), out, overwrite=True, progress=True)
    seconds, cpu_s = time.perf_counter() - start, time.process_time() - cpu_start
    result = {
        "revision": revision(),
        "seconds": seconds,
        "cpu_s": cpu_s,
        "data_s": record["data_s"],
        "train_s": record["train_s"],
        "epochs": record["epoch"],
        "val": record["val"],
        "load_average": os.getloadavg(),
        "cpus": os.cpu_count(),
    }
    write_json(Path(__file__).parent / "results" / "belief_train_time.json", result)
    print(json.dumps(result, indent=2))
    print(
        f"belief trained from scratch in {seconds / 60:.1f} min (target 30 min; "
        f"{cpu_s / 60:.1f} min of CPU time, load average {os.getloadavg()[0]:.1f})"
    )


if __name__ == "__main__":
    main()
