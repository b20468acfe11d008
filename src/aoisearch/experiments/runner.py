"""Run methods x maps x seeds, batched, locally or on Ray, and summarise every metric.

Missions are (map i, seed j) for i < num_maps, j < num_seeds, numbered ``i * num_seeds + j``; the
seed of mission (i, j) is a pure function of (``EvalConfig.seed``, i, j), so every method flies from
the same start cells and a rerun gives the same numbers bit for bit, whatever the backend, the
batch size or the number of workers (the world and every policy are per-mission deterministic).

The work is cut into units of one method over a chunk of ``batch_size`` consecutive missions: one
:class:`~aoisearch.sim.World` per unit. Units run in this process, in local worker processes, or
as Ray tasks; the results are reassembled by mission number. With an output folder every finished
unit is kept on disk (:mod:`aoisearch.experiments.store`): Ctrl-C or SIGTERM ends the workers
quietly and raises :class:`~aoisearch.experiments.store.EvaluationInterruptedError`, and ``resume``
flies only the units not yet finished.

A map whose truth holds no AoI (Σ g = 0) has no AoI coverage (0/0): it is named in a warning and
in ``summary["maps_without_aoi"]``, its missions count in flown coverage and imaged area but are
left out of every AoI metric (``n_aoi`` missions); an evaluation whose maps all lack AoI is refused.

With ``WorldConfig.return_home`` (``aoisearch evaluate --return-home``) a mission ends when its
drone lands home (:mod:`aoisearch.sim.battery`); its curves hold their landing values to step T,
so every AoI metric is measured at landing, and ``return_home`` counts landings and failures.

``summary.json`` (written by :func:`aoisearch.experiments.results.save_results`)::

    {"methods": {NAME: {"n": int, "label": str, "uses_ground_truth": bool, "unit_time_s": float,
                        "aoi_coverage": {"mean": float, "std": float},
                        "flown_coverage": {...}, "imaged_area": {...},
                        "steps_to_aoi": {"50": {...}, "70": {...}, "90": {...}},
                        "steps_to_aoi_not_reached": {"50": int, "70": int, "90": int},
                        "aoi_at": {"1000": {...}, "3000": {...}, "6000": {...}, "18000": {...}},
                        "aoi_auc": {...},
                        "return_home": {"reserve_steps": int, "landed": int, "failed": int,
                                        "landed_share": float, "steps_flown": {...},
                                        "budget_left": {...}}}},  # with return_home only
     "steps": T, "maps": [map names], "seeds": [seed indices], "mission_seeds": [[...] per map],
     "maps_without_aoi": [map names], "source": str,
     (K > 1 drones per mission, each method also: "drones": K, "overlap": {...},
      "drone_steps_to_aoi": {"50": {...}, ...}: K x the wall-clock steps to each level)
     "config": {... "world": the world actually flown (budget_steps = T)}, "wall_time_s": float}
"""

from __future__ import annotations

import os
import signal
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from aoisearch.config import check_choice, check_int, to_dict
from aoisearch.errors import ConfigError
from aoisearch.experiments.metrics import (
    CURVE_NAMES,
    fleet_summary,
    landing_summary,
    method_summary,
)
from aoisearch.experiments.store import EvaluationInterruptedError, UnitStore, fingerprint
from aoisearch.experiments.units import (
    FLEET_NAMES,
    Grid,
    UnitResult,
    WorkUnit,
    quiet_worker,
    run_unit,
)
from aoisearch.policies import check_policy_names, make_policy
from aoisearch.sim import WorldConfig
from aoisearch.sim.battery import map_home
from aoisearch.sim.fleet import check_drones

BACKENDS = ("local", "ray")


@dataclass(frozen=True, kw_only=True)
class EvalConfig:
    """One evaluation: which methods, on which maps, with how many seeds and steps, run where."""

    methods: tuple[str, ...]
    """Registered method names (``aoisearch.policies.policy_names()``)."""
    maps: str = "paper"
    """A preset name or a folder of ``.npz`` maps (``aoisearch.scenario.load_maps``)."""
    num_maps: int | None = None
    """How many maps of the source (None: the preset's default, or the whole folder)."""
    map_seed: int = 0
    """Base seed of generated presets."""
    num_seeds: int = 5
    """Missions per map, each from its own seed (start cell, random actions)."""
    seed: int = 0
    """Base of the mission seeds."""
    budget_steps: int = 18_000
    """T, the steps of every mission."""
    batch_size: int = 50
    """Missions per world (per work unit)."""
    backend: str = "local"
    """'local' (this process or local worker processes) or 'ray' (Ray tasks)."""
    num_workers: int = 0
    """Worker processes or Ray CPUs; 0: one per CPU core, at most one per work unit."""
    ray_address: str | None = None
    """Address of an existing Ray cluster; None starts a local Ray instance."""
    method_options: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """Options per method, passed to ``make_policy(name, **options)``."""
    world: WorldConfig = field(default_factory=WorldConfig)
    """The world's parameters; its budget is replaced by ``budget_steps``."""
    drones: int = 1
    """K drones per mission, sharing its map (:mod:`aoisearch.sim.fleet`); each has the budget."""

    def __post_init__(self) -> None:
        owner = "EvalConfig"
        object.__setattr__(self, "methods", check_policy_names(self.methods))
        if self.num_maps is not None:
            check_int(owner, "num_maps", self.num_maps, 1)
        check_int(owner, "map_seed", self.map_seed, 0)
        check_int(owner, "num_seeds", self.num_seeds, 1, 100_000)
        check_int(owner, "seed", self.seed, 0)
        check_int(owner, "budget_steps", self.budget_steps, 1, 10_000_000)
        check_int(owner, "batch_size", self.batch_size, 1, 100_000)
        check_choice(owner, "backend", self.backend, BACKENDS)
        object.__setattr__(self, "drones", check_drones(self.drones))
        check_int(owner, "num_workers", self.num_workers, 0, 4096)
        unknown = sorted(set(self.method_options) - set(self.methods))
        if unknown:
            raise ConfigError(
                f"EvalConfig.method_options names methods that are not evaluated: "
                f"{', '.join(unknown)}; evaluated: {', '.join(self.methods)}"
            )
        for name in self.methods:  # build each once so a bad option fails before any work
            make_policy(name, **dict(self.method_options.get(name, {})))

    @property
    def world_config(self) -> WorldConfig:
        """The world of every mission, with T = ``budget_steps`` and the history recorded."""
        return replace(self.world, budget_steps=self.budget_steps, record_history=True)


def mission_seed(base: int, map_index: int, seed_index: int) -> int:
    """The seed of mission (map, seed): independent of the method, the batch and the backend."""
    state = np.random.SeedSequence([base, map_index, seed_index]).generate_state(1)
    return int(state[0])


def mission_seeds(base: int, map_of: np.ndarray, seed_of: np.ndarray) -> np.ndarray:
    """(n,) int64 :func:`mission_seed` of missions (map_of[i], seed_of[i])."""
    seeds = [mission_seed(base, int(m), int(j)) for m, j in zip(map_of, seed_of, strict=True)]
    return np.asarray(seeds, dtype=np.int64)


def mission_table(config: EvalConfig, num_maps: int) -> tuple[np.ndarray, ...]:
    """(map index, seed index, seed), each (n,) int64, of missions 0..n-1."""
    ids = np.arange(num_maps * config.num_seeds, dtype=np.int64)
    map_of, seed_of = np.divmod(ids, config.num_seeds)
    return map_of, seed_of, mission_seeds(config.seed, map_of, seed_of)


@dataclass
class EvalResult:
    """Everything an evaluation measured; :mod:`aoisearch.experiments.results` saves it."""

    summary: dict[str, Any]
    curves: dict[str, dict[str, np.ndarray]]  # method -> curve name -> (n, T+1) float32
    map_index: np.ndarray  # (n,) map of each mission
    seed_index: np.ndarray  # (n,) seed index of each mission
    mission_seeds: np.ndarray  # (n,) seed of each mission
    sample_visits: dict[str, np.ndarray]  # method -> (H, W) visit counts of mission 0
    sample_truth: np.ndarray  # (H, W) ground truth of mission 0's map


def plan_units(config: EvalConfig, maps: Sequence[Any], *, single_thread: bool) -> list[WorkUnit]:
    """Cut the evaluation into (method, chunk of missions) units, each with the maps it needs."""
    map_of, _, seeds = mission_table(config, len(maps))
    n = map_of.size
    ids = np.arange(n, dtype=np.int64)
    grids = [
        Grid(np.asarray(m.truth), np.asarray(m.detector), getattr(m, "nofly", None), map_home(m, i))
        for i, m in enumerate(maps)
    ]
    units = []
    for method in config.methods:
        options = dict(config.method_options.get(method, {}))
        for lo in range(0, n, config.batch_size):
            chunk = ids[lo : lo + config.batch_size]
            used, local = np.unique(map_of[chunk], return_inverse=True)
            units.append(
                WorkUnit(
                    method=method,
                    options=options,
                    maps=tuple(grids[int(m)] for m in used),
                    local_map=local.astype(np.int64),
                    mission_ids=chunk,
                    seeds=seeds[chunk],
                    world=config.world_config,
                    keep_visits=0 if lo == 0 else None,
                    single_thread=single_thread,
                    drones=config.drones,
                )
            )
    return units


Done = Callable[[UnitResult], None]


def _run_local(units: list[WorkUnit], workers: int, done: Done) -> None:
    if workers <= 1:
        for unit in units:
            done(run_unit(unit))
        return
    # spawn, not fork: Numba's thread pool and Ray are not fork-safe; workers ignore Ctrl-C
    pool = ProcessPoolExecutor(workers, mp_context=get_context("spawn"), initializer=quiet_worker)
    futures = []
    try:
        # workers start while submitting: with SIGINT ignored meanwhile they inherit "ignore"
        # across exec, so a Ctrl-C during their start-up (imports) prints no traceback either
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            futures = [pool.submit(run_unit, u) for u in units]
        finally:
            signal.signal(signal.SIGINT, previous)
        for future in as_completed(futures):
            done(future.result())
    except BaseException:
        # Stop the workers, reap them, then close the parent's end of the result pipe: a worker
        # stopped while sending a result leaves a partial message that the pool's manager thread
        # would otherwise wait on forever (seen under load: Ctrl-C hung with two zombie workers).
        # The pool then sees itself broken and fails the pending futures itself (cancelling them
        # here first makes CPython 3.11's manager thread raise InvalidStateError). No public API.
        processes = list(getattr(pool, "_processes", {}).values())
        for process in processes:
            process.terminate()
        for process in processes:
            process.join(10)
            if process.is_alive():
                process.kill()
                process.join()
        writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
        if writer is not None:
            writer.close()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM stops an evaluation as Ctrl-C does (finished units kept), in the main thread."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_ray(units: list[WorkUnit], workers: int, address: str | None, done: Done) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ConfigError("backend 'ray' needs Ray: pip install 'aoisearch[distributed]'") from exc
    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(run_unit)
        pending = [task.remote(u) for u in units]
        try:
            while pending:
                finished, pending = ray.wait(pending, num_returns=1)
                for result in ray.get(finished):
                    done(result)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
    finally:
        if started:
            ray.shutdown()


def _map_names(maps: Sequence[Any]) -> list[str]:
    names = []
    for i, m in enumerate(maps):
        meta = getattr(m, "meta", None)
        names.append(str(meta.get("name", f"map_{i}")) if isinstance(meta, dict) else f"map_{i}")
    return names


def load_eval_maps(config: EvalConfig) -> list[Any]:
    """The maps of an evaluation, from its preset or folder."""
    from aoisearch.scenario import load_maps

    return load_maps(config.maps, count=config.num_maps, seed=config.map_seed)


def maps_without_aoi(maps: Sequence[Any]) -> list[int]:
    """Indices of the maps whose ground truth holds no AoI (Σ g = 0: AoI coverage is 0/0)."""
    return [i for i, m in enumerate(maps) if not float(np.asarray(m.truth).sum()) > 0.0]


def evaluate(
    config: EvalConfig,
    maps: Sequence[Any] | None = None,
    *,
    progress: bool = True,
    out: str | Path | None = None,
    resume: bool = False,
) -> EvalResult:
    """Run the evaluation and summarise it.

    Args:
        config: what to run.
        maps: the maps (objects with ``truth`` and ``detector``); default loaded from
            ``config.maps``.
        progress: show a progress bar over the work units.
        out: keep every finished unit in ``OUT/units`` (see :mod:`aoisearch.experiments.store`).
        resume: with ``out``, load the units an interrupted run of the same evaluation finished
            and fly only the rest.

    Raises:
        EvaluationInterruptedError: Ctrl-C or SIGTERM (the finished units are kept in ``out``).
        ConfigError: no maps, or no map holds any AoI; ``resume`` of another evaluation.
    """
    t0 = time.perf_counter()
    maps = list(maps) if maps is not None else load_eval_maps(config)
    if not maps:
        raise ConfigError(f"map source {config.maps!r} gave no maps")
    names = _map_names(maps)
    empty = maps_without_aoi(maps)
    if len(empty) == len(maps):
        raise ConfigError(
            f"no map of {config.maps!r} holds any AoI (every truth grid sums to 0), so AoI "
            "coverage is undefined: use maps with AoI"
        )
    if empty:
        warnings.warn(
            f"{len(empty)} of {len(maps)} maps hold no AoI ({', '.join(names[i] for i in empty)}):"
            " their missions are left out of the AoI metrics (AoI coverage would be 0/0)",
            UserWarning,
            stacklevel=2,
        )
    units_per_method = -(-len(maps) * config.num_seeds // config.batch_size)
    num_units = units_per_method * len(config.methods)
    workers = config.num_workers or os.cpu_count() or 1
    workers = min(workers, num_units)
    in_process = config.backend == "local" and workers <= 1
    units = plan_units(config, maps, single_thread=not in_process)
    store = None if out is None else UnitStore(out, fingerprint(config, maps), resume=resume)
    results: list[UnitResult] = []
    todo = []
    for unit in units:
        kept = None if store is None else store.load(unit)
        if kept is not None:
            results.append(kept)
        else:
            todo.append(unit)
    if results and progress:
        print(f"resuming: {len(results)} of {len(units)} units already done, flying {len(todo)}")
    with tqdm(
        total=len(units), initial=len(results), desc="evaluate", unit="unit", disable=not progress
    ) as bar:

        def done(result: UnitResult) -> None:
            if store is not None:
                store.save(result)
            results.append(result)
            bar.update()

        try:
            with _sigterm_as_interrupt():
                if config.backend == "ray":
                    _run_ray(todo, workers, config.ray_address, done)
                else:
                    _run_local(todo, workers, done)
        except KeyboardInterrupt:
            raise EvaluationInterruptedError(
                len(results), len(units), None if out is None else Path(out)
            ) from None
    n = len(maps) * config.num_seeds
    T = config.budget_steps
    curves = {m: {c: np.zeros((n, T + 1), np.float32) for c in CURVE_NAMES} for m in config.methods}
    fleet = {m: {k: np.zeros(n) for k in FLEET_NAMES} for m in config.methods}
    visits: dict[str, np.ndarray] = {}
    uses_truth: dict[str, bool] = {}
    unit_seconds = dict.fromkeys(config.methods, 0.0)
    landed = {m: np.zeros(n, np.bool_) for m in config.methods}
    steps_flown = {m: np.full(n, T, np.int64) for m in config.methods}
    for res in results:
        unit_seconds[res.method] += res.wall_s
        for c in CURVE_NAMES:
            curves[res.method][c][res.mission_ids] = res.curves[c]
        for k, values in res.fleet.items():
            fleet[res.method][k][res.mission_ids] = values
        if res.landed is not None and res.steps_flown is not None:
            landed[res.method][res.mission_ids] = res.landed
            steps_flown[res.method][res.mission_ids] = res.steps_flown
        if res.visits is not None:
            visits[res.method] = res.visits
        uses_truth[res.method] = res.uses_ground_truth
    map_of, seed_of, seeds = mission_table(config, len(maps))
    with_aoi = ~np.isin(map_of, empty)
    world = config.world_config
    methods = {}
    for m in config.methods:
        label = f"{m} (oracle)" if uses_truth[m] else m
        methods[m] = {
            "label": label,
            "uses_ground_truth": uses_truth[m],
            "unit_time_s": round(unit_seconds[m], 3),
            **method_summary(curves[m], aoi_missions=with_aoi if empty else None),
        }
        if config.drones > 1:
            methods[m].update(fleet_summary(methods[m], fleet[m], config.drones))
        if world.return_home:
            methods[m]["return_home"] = landing_summary(
                landed[m], steps_flown[m], T, world.reserve_steps
            )
    summary = {
        "methods": methods,
        "steps": T,
        "maps": names,
        "maps_without_aoi": [names[i] for i in empty],
        "seeds": list(range(config.num_seeds)),
        "mission_seeds": seeds.reshape(len(maps), config.num_seeds).tolist(),
        "source": str(config.maps),
        "config": {**to_dict(config), "world": to_dict(config.world_config)},
        "wall_time_s": round(time.perf_counter() - t0, 3),
    }
    return EvalResult(
        summary, curves, map_of, seed_of, seeds, visits, np.asarray(maps[0].truth, np.float32)
    )
