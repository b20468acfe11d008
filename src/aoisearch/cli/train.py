"""``aoisearch train``: train the sub-policies (``navigate`` = pi_n, ``exploit`` = pi_r).

Each command takes a preset (``fast``, the default, or ``paper``; or ``--config FILE``), the maps,
the number of environment steps, a seed and an output folder; ``--resume`` continues a killed run
from its last checkpoint (same final weights as an uninterrupted run). More commands (``mission``,
``curiosity``, ``belief``, ``viewpolicy``) are added to this app below.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from aoisearch.cli.train_belief import belief as belief_command
from aoisearch.cli.train_options import OVERWRITE, PROGRESS, RESUME
from aoisearch.cli.train_viewpolicy import viewpolicy as viewpolicy_command

if TYPE_CHECKING:
    from aoisearch.training.driver import Trainer
    from aoisearch.training.presets import Preset

app = typer.Typer(
    help="Train the learned sub-policies (recurrent DDQN for pi_n, recurrent A2C for pi_r).",
    no_args_is_help=True,
)

_PRESET = typer.Option("fast", "--preset", help="Built-in preset: fast (default) or paper.")
_CONFIG = typer.Option(None, "--config", help="A preset TOML file (see configs/agents/).")
_MAPS = typer.Option(None, "--maps", help="Training maps: a scenario preset or a folder of .npz.")
_NUM_MAPS = typer.Option(None, "--num-maps", help="Maps to generate or load (default 35).")
_EVAL_MAPS = typer.Option(None, "--eval-maps", help="Held-out maps (preset or folder).")
_NUM_EVAL = typer.Option(None, "--num-eval-maps", help="Held-out maps to use (default 5).")
_STEPS = typer.Option(None, "--steps", help="Environment steps (default: the preset's).")
_SEED = typer.Option(0, "--seed", help="Seed of initialisation, exploration and missions.")
_OUT = typer.Option(..., "--out", help="Run folder: checkpoints, logs, curves, final weights.")
_THREADS = typer.Option(1, "--threads", help="CPU threads for torch and numba (1 is best shared).")
_ROUND = typer.Option(None, "--round-steps", help="Steps between checkpoints/evaluations.")
_NO_LSTM = typer.Option(
    False, "--no-lstm", help="The ablation: a fully-connected layer for the LSTM."
)
_ABLATION = typer.Option(
    None,
    "--ablation",
    help="A Table II ablation: no_V (no visit counts), binary_V, no_m (no ego map) or no_LSTM.",
)
ABLATION_VARIANTS = ("no_V", "binary_V", "no_m", "no_LSTM")


def _train(
    task: str,
    preset: str,
    config: Path | None,
    maps: str | None,
    num_maps: int | None,
    eval_maps: str | None,
    num_eval_maps: int | None,
    steps: int | None,
    seed: int,
    out: Path,
    resume: bool,
    threads: int,
    round_steps: int | None,
    progress: bool,
    no_lstm: bool,
    ablation: str | None = None,
    overwrite: bool = False,
) -> None:
    import numba
    import torch

    from aoisearch.fileio import check_out_dir
    from aoisearch.training import presets
    from aoisearch.training.driver import load_run_maps, run_training

    check_out_dir(out)

    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    chosen = presets.load_preset_file(task, config) if config else presets.get_preset(task, preset)
    changes: dict[str, object] = {"seed": seed, "progress": progress}
    for key, value in (
        ("maps", maps),
        ("num_maps", num_maps),
        ("eval_maps", eval_maps),
        ("num_eval_maps", num_eval_maps),
        ("steps", steps),
        ("round_steps", round_steps),
    ):
        if value is not None:
            changes[key] = value
    run = dataclasses.replace(chosen.run, **changes)  # type: ignore[arg-type]
    if no_lstm:
        chosen = _with_ablation(chosen, "no_LSTM")
    if ablation is not None:
        chosen = _with_ablation(chosen, ablation)
    train_maps, held_out = load_run_maps(run)
    trainer: Trainer
    if task == "navigate":
        from aoisearch.training.navigate import NavigateTrainer

        assert isinstance(chosen, presets.NavigatePreset)
        trainer = NavigateTrainer(
            chosen.ddqn, chosen.env, train_maps, held_out, run.seed, run.eval_episodes
        )
    else:
        from aoisearch.training.exploit import ExploitTrainer

        assert isinstance(chosen, presets.ExploitPreset)
        trainer = ExploitTrainer(
            chosen.a2c, chosen.env, train_maps, held_out, run.seed, run.eval_episodes
        )
    summary = run_training(trainer, run, out, resume=resume, overwrite=overwrite)
    typer.echo(json.dumps(summary, indent=2, default=str))


def _with_ablation(chosen: Preset, variant: str) -> Preset:
    """The preset with one of the paper's ablations (Table II) switched on.

    ``no_LSTM`` replaces the recurrent layer by a fully-connected one; ``no_V``, ``binary_V`` and
    ``no_m`` set the environment's :class:`~aoisearch.envs.config.AblationConfig`.
    """
    from aoisearch.config import check_choice

    check_choice("train", "ablation", variant, ABLATION_VARIANTS)
    if variant == "no_LSTM":
        field = "ddqn" if hasattr(chosen, "ddqn") else "a2c"
        algo = getattr(chosen, field)
        network = dataclasses.replace(algo.network, recurrent=False)
        return dataclasses.replace(chosen, **{field: dataclasses.replace(algo, network=network)})  # type: ignore[call-overload]
    switch = {"no_V": "no_visits", "binary_V": "binary_visits", "no_m": "no_ego_map"}[variant]
    env = chosen.env
    ablation = dataclasses.replace(env.ablation, **{switch: True})
    new_env: Any = dataclasses.replace(env, ablation=ablation)  # the same type as chosen.env
    return dataclasses.replace(chosen, env=new_env)


def _sub_policy_command(task: str, doc: str) -> Callable[..., None]:
    """The ``train navigate`` / ``train exploit`` command: the same options for both tasks."""

    def command(
        preset: str = _PRESET,
        config: Path | None = _CONFIG,
        maps: str | None = _MAPS,
        num_maps: int | None = _NUM_MAPS,
        eval_maps: str | None = _EVAL_MAPS,
        num_eval_maps: int | None = _NUM_EVAL,
        steps: int | None = _STEPS,
        seed: int = _SEED,
        out: Path = _OUT,
        resume: bool = RESUME,
        threads: int = _THREADS,
        round_steps: int | None = _ROUND,
        progress: bool = PROGRESS,
        no_lstm: bool = _NO_LSTM,
        ablation: str | None = _ABLATION,
        overwrite: bool = OVERWRITE,
    ) -> None:
        _train(
            task, preset, config, maps, num_maps, eval_maps, num_eval_maps, steps, seed, out,
            resume, threads, round_steps, progress, no_lstm, ablation, overwrite,
        )  # fmt: skip

    command.__doc__ = doc
    return command


_NAVIGATE_DOC = "Train pi_n (target-directed navigation) with recurrent double DQN on Navigate-v0."
_EXPLOIT_DOC = "Train pi_r (AoI exploitation) with recurrent A2C on Exploit-v0."
app.command("navigate")(_sub_policy_command("navigate", _NAVIGATE_DOC))
app.command("exploit")(_sub_policy_command("exploit", _EXPLOIT_DOC))


@app.command()
def curiosity(
    steps: int = typer.Option(600_000, "--steps", help="Environment steps, over all missions."),
    seed: int = _SEED,
    out: Path = _OUT,
    maps: str | None = _MAPS,
    num_maps: int | None = _NUM_MAPS,
    extrinsic_coef: float = typer.Option(
        0.0, "--extrinsic-coef", help="Weight of the AoI reward beside RND (0: pure curiosity)."
    ),
    budget: int = typer.Option(18_000, "--budget", help="Budget T of every training mission."),
    threads: int = _THREADS,
    overwrite: bool = OVERWRITE,
) -> None:
    """Train the curiosity baseline: SB3 PPO on Mission-v0 rewarded by the RND bonus."""
    from aoisearch.fileio import check_out_dir

    check_out_dir(out)
    try:
        from aoisearch.agents.algorithms.rnd import RndConfig
        from aoisearch.training.curiosity import CuriosityTrainConfig, train_curiosity
    except ModuleNotFoundError as exc:
        typer.echo(f"error: {exc}; install the RL extra: pip install 'aoisearch[rl]'", err=True)
        raise typer.Exit(2) from exc
    changes: dict[str, object] = {} if maps is None else {"maps": maps}
    if num_maps is not None:
        changes["num_maps"] = num_maps
    config = CuriosityTrainConfig(
        steps=steps, seed=seed, budget_steps=budget, threads=threads,
        rnd=RndConfig(extrinsic_coef=extrinsic_coef), **changes,  # type: ignore[arg-type]
    )  # fmt: skip
    from aoisearch.agents.checkpoint import prepare_run
    from aoisearch.policies.curiosity import WEIGHTS_STEM

    # SB3's PPO has no exact resume here: an existing run is kept unless --overwrite
    prepare_run(out, resume=False, overwrite=overwrite, outputs=(WEIGHTS_STEM, "progress.csv"))
    stem = train_curiosity(config, out)
    typer.echo(f"wrote {stem}.safetensors, {stem}.json and {out / 'progress.csv'}")


_WEIGHTS = typer.Option(
    None, "--weights", help="Folder of navigate.* and exploit.* to start from (default: shipped)."
)


@app.command()
def mission(
    weights: Path | None = _WEIGHTS,
    episodes: int = typer.Option(100, "--episodes", help="Full missions to train in (paper: 100)."),
    budget: int = typer.Option(
        18_000, "--budget", help="Budget T of every mission (and of the held-out evaluation)."
    ),
    num_missions: int = typer.Option(16, "--num-missions", help="Missions flown at once."),
    lr_scale: float = typer.Option(
        0.3, "--lr-scale", help="Learning rates = the checkpoints' times this."
    ),
    epsilon: float | None = typer.Option(
        None, "--epsilon", help="pi_n's exploration rate (default: its epsilon_min)."
    ),
    no_shaping: bool = typer.Option(
        False, "--no-shaping", help="Bare R_n / R_e, without the checkpoints' shaping terms."
    ),
    maps: str = typer.Option("paper", "--maps", help="Training maps: a preset or a folder."),
    num_maps: int = typer.Option(35, "--num-maps", help="Training maps to generate or load."),
    maps_seed: int = typer.Option(1000, "--maps-seed", help="Seed of generated training maps."),
    eval_maps: str = typer.Option(
        "paper", "--eval-maps", help="Held-out maps (default: the harness's 20 test maps)."
    ),
    num_eval_maps: int = typer.Option(20, "--num-eval-maps", help="Held-out maps to use."),
    eval_seeds: int = typer.Option(5, "--eval-seeds", help="Missions per held-out map."),
    seed: int = _SEED,
    out: Path = _OUT,
    resume: bool = RESUME,
    threads: int = _THREADS,
    progress: bool = PROGRESS,
    overwrite: bool = OVERWRITE,
) -> None:
    """Fine-tune pi_n and pi_r jointly inside full adaptive missions, then evaluate on held-out
    maps before and after (OUT/navigate.*, OUT/exploit.*, OUT/mission_report.json)."""
    import numba
    import torch

    from aoisearch.config import check_int
    from aoisearch.errors import ConfigError
    from aoisearch.fileio import check_out_dir
    from aoisearch.policies.adaptive import AdaptiveConfig
    from aoisearch.policies.learned import weights_dir
    from aoisearch.scenario import load_maps
    from aoisearch.training.finetune.config import MissionTrainConfig, check_weights
    from aoisearch.training.finetune.run import finetune_missions

    check_out_dir(out)
    owner = "train mission"
    for name, value, low in (("episodes", episodes, 1), ("num_maps", num_maps, 1),
                             ("num_eval_maps", num_eval_maps, 1), ("eval_seeds", eval_seeds, 1),
                             ("threads", threads, 1), ("seed", seed, 0)):  # fmt: skip
        check_int(owner, name, value, low)
    folder = weights if weights is not None else weights_dir()
    check_weights(folder)
    config = MissionTrainConfig(
        budget_steps=budget, num_missions=num_missions, lr_scale=lr_scale, epsilon=epsilon,
        shaping=not no_shaping, adaptive=AdaptiveConfig(weights=str(folder.resolve())),
    )  # fmt: skip
    eval_seed = 0  # the evaluation harness's map seed: these are its test maps
    if Path(maps).resolve() == Path(eval_maps).resolve() and (
        Path(maps).is_dir() or maps_seed == eval_seed
    ):
        raise ConfigError(
            f"the training maps ({maps!r}, seed {maps_seed}) are the held-out evaluation maps; "
            "train on other maps (e.g. --maps-seed 1000) so the evaluation stays honest"
        )
    torch.set_num_threads(threads)
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))

    def get(source: str, count: int, map_seed: int) -> list:
        if Path(source).is_dir():
            return list(load_maps(source))[:count]
        return list(load_maps(source, count=count, seed=map_seed))

    report = finetune_missions(
        config, get(maps, num_maps, maps_seed), get(eval_maps, num_eval_maps, eval_seed), out,
        episodes=episodes, seed=seed, resume=resume, eval_seeds=eval_seeds, progress=progress,
        overwrite=overwrite,
    )  # fmt: skip
    held_out = report["held_out"]
    lines = {
        when: {k: held_out[when][k] for k in ("missions", "aoi_coverage", "flown_coverage")}
        for when in ("before", "after")
    }
    typer.echo(json.dumps({"held_out": lines, "train_seconds": report["train_seconds"],
                           "out": str(out)}, indent=2))  # fmt: skip


app.command("belief")(belief_command)
app.command("viewpolicy")(viewpolicy_command)
