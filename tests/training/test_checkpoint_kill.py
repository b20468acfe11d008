"""A trainer SIGKILLed at every file boundary of its checkpoint writes resumes to the same weights.

The kill is deterministic: a forked child trainer runs with
``AOISEARCH_KILL_AT_CHECKPOINT_BOUNDARY=k`` and sends itself SIGKILL at the k-th boundary (after a
file, after the commit rename, after the pruning; over every checkpoint of the run, the final
weights included). The parent resumes the killed run with ``--resume`` semantics and checks the
final weights equal an uninterrupted run's. k grows until the child finishes without a kill, so
every boundary the code has is covered, whatever their number.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from aoisearch.agents import checkpoint as ckpt_mod
from aoisearch.agents.checkpoint import KILL_AT_BOUNDARY_ENV, checkpoint_dirs
from aoisearch.training.driver import RunConfig, run_training

from .test_train import exp_trainer

RUN = RunConfig(steps=512, round_steps=256, log_every=128, progress=False, eval_episodes=4)


def _killed_child(k: int, out: Path, maps: list, eval_maps: list) -> int:
    """Fork a trainer that kills itself at boundary ``k``; its wait status."""
    pid = os.fork()
    if pid == 0:  # the child: train until the hook kills it (or to the end)
        code = 1
        try:
            os.environ[KILL_AT_BOUNDARY_ENV] = str(k)
            ckpt_mod._boundaries_passed = 0
            run_training(exp_trainer(maps, eval_maps), RUN, out)
            code = 0
        finally:
            os._exit(code)
    _, status = os.waitpid(pid, 0)
    return status


@pytest.mark.slow
@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_sigkill_at_every_checkpoint_boundary_then_resume(
    tmp_path: Path, tiny_maps: list, tiny_eval_maps: list
) -> None:
    assert KILL_AT_BOUNDARY_ENV not in os.environ
    run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, tmp_path / "full")
    want = load_file(tmp_path / "full" / "exploit.safetensors")
    killed_at = []
    for k in range(1, 40):
        out = tmp_path / f"kill{k}"
        status = _killed_child(k, out, tiny_maps, tiny_eval_maps)
        if os.WIFEXITED(status):
            assert os.WEXITSTATUS(status) == 0
            break
        assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
        killed_at.append(k)
        # never two half checkpoints, and at most one folder that is not complete
        assert len(checkpoint_dirs(out)) <= 2
        summary = run_training(exp_trainer(tiny_maps, tiny_eval_maps), RUN, out, resume=True)
        assert summary["steps"] == RUN.steps
        got = load_file(out / "exploit.safetensors")
        assert got.keys() == want.keys()
        for key in want:
            assert torch.equal(got[key], want[key]), (k, key)
        assert not list((out / "checkpoints").glob(".*")), "a killed write's temporary was kept"
    else:
        pytest.fail("the child was still killed at boundary 39: the hook never ran out")
    # 2 rounds x (state, weights, json, commit, prune) + final (weights, json)
    assert len(killed_at) == 12, killed_at
