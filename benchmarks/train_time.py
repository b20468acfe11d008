"""Wall time to train both sub-policies from scratch with the ``fast`` preset.

Runs ``aoisearch train navigate`` and ``aoisearch train exploit`` (the same code, in-process) with
the preset's steps on the ``paper`` training maps (35 maps, seed 1000; the 20 test maps use seed
0), one after the other, and prints a table: steps, wall seconds, steps/s, the final held-out
evaluation. Writes ``benchmarks/results/train_time.json`` stamped with the git revision, the
machine and its load average (the machine may be shared: a loaded CPU slows training down).

Run: ``.venv/bin/python benchmarks/train_time.py [--out DIR] [--threads 1] [--scale 1.0]``
(``--scale 0.1`` trains a tenth of the steps, to check the script quickly).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from pathlib import Path

from _common import revision, write_json


def main() -> None:
    """Train both sub-policies and report the times."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="runs/train_time", help="run folders go here")
    parser.add_argument("--threads", type=int, default=1, help="torch and numba threads")
    parser.add_argument("--scale", type=float, default=1.0, help="fraction of the preset steps")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    import numba
    import torch

    from aoisearch.training.driver import load_run_maps, run_training
    from aoisearch.training.exploit import ExploitTrainer
    from aoisearch.training.navigate import NavigateTrainer
    from aoisearch.training.presets import get_preset

    torch.set_num_threads(args.threads)
    numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    rows = []
    load_before = os.getloadavg()
    total_start = time.perf_counter()
    for task in ("navigate", "exploit"):
        preset = get_preset(task, "fast")
        steps = max(int(preset.run.steps * args.scale), 1)
        rounds = max(int(preset.run.round_steps * args.scale), 1)
        run = dataclasses.replace(preset.run, steps=steps, round_steps=rounds, seed=args.seed)
        start = time.perf_counter()
        maps, eval_maps = load_run_maps(run)
        if task == "navigate":
            trainer = NavigateTrainer(
                preset.ddqn, preset.env, maps, eval_maps, run.seed, run.eval_episodes
            )
        else:
            trainer = ExploitTrainer(
                preset.a2c, preset.env, maps, eval_maps, run.seed, run.eval_episodes
            )
        summary = run_training(trainer, run, Path(args.out) / task)  # type: ignore[arg-type]
        wall = time.perf_counter() - start
        rows.append({"task": task, "wall_seconds": wall, **summary})
    total = time.perf_counter() - total_start
    print(f"{'task':<10}{'steps':>10}{'wall s':>10}{'steps/s':>10}  final evaluation")
    for r in rows:
        ev = r["evaluation"]
        brief = ", ".join(f"{k}={v:.3g}" for k, v in ev.items() if k != "episodes")
        print(
            f"{r['task']:<10}{r['steps']:>10}{r['wall_seconds']:>10.0f}"
            f"{r['steps_per_second']:>10.0f}  {brief}"
        )
    print(f"total: {total:.0f} s ({total / 60:.1f} min)")
    result = {
        "revision": revision(),
        "machine": platform.platform(),
        "cpus": os.cpu_count(),
        "threads": args.threads,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "scale": args.scale,
        "total_seconds": total,
        "runs": rows,
    }
    out = Path(__file__).resolve().parent / "results" / "train_time.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    write_json(out, result)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
