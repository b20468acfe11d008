"""Wall time to train the ``viewpolicy`` scorer from scratch (issue target: 30 minutes).

Runs ``aoisearch train viewpolicy`` (in-process, the shipped weights' config: see
``weights/viewpolicy.json``) into a fresh folder: the DAgger rollouts on the training maps and
the fits. Prints the wall and CPU seconds and the last iteration's scalars; writes
``benchmarks/results/viewpolicy_train_time.json`` stamped with the git revision and the load
average before and after (the machine may be shared).

Run: ``.venv/bin/python benchmarks/viewpolicy_train_time.py [--out runs/viewpolicy_bench]``
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import time
from pathlib import Path

from _common import machine_stamp, write_json


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/viewpolicy_bench", help="run folder (replaced)")
    args = parser.parse_args()
    from aoisearch.policies.viewpolicy import load_scorer
    from aoisearch.training.viewpolicy_train import ViewPolicyTrainConfig, train_viewpolicy

    _, doc = load_scorer()
    out = Path(args.out)
    shutil.rmtree(out, ignore_errors=True)
    load_before = os.getloadavg()[0]
    start, cpu = time.perf_counter(), time.process_time()
    config = ViewPolicyTrainConfig(**doc["config"])
    record = train_viewpolicy(config, out, overwrite=True, progress=True)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    result = {
        **machine_stamp(load_before), "seconds": seconds, "cpu_seconds": cpu,
        "train_s": record["train_s"],
        "iterations": record["iteration"], "last": record["last"],
    }  # fmt: skip
    write_json(Path(__file__).parent / "results" / "viewpolicy_train_time.json", result)
    print(json.dumps(result, indent=2))
    print(
        f"viewpolicy scorer trained from scratch in {seconds / 60:.1f} min wall, "
        f"{cpu / 60:.1f} min of CPU time (target 30 min; load average {load_before:.1f} at the "
        "start: on a shared machine the CPU time is the comparable figure)"
    )


if __name__ == "__main__":
    main()
