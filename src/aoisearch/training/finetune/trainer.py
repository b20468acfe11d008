"""Joint fine-tuning of pi_n and pi_r inside full missions ("both together for 100 full missions").

:class:`MissionTrainer` flies B full missions at once over training maps under the very
controller the ``adaptive`` method flies with (a :class:`~aoisearch.policies.RegionController`
with the selector, region grid, hand-over and stall rules of an
:class:`~aoisearch.policies.adaptive.AdaptiveConfig`) and goes on training both networks:

- steps flown in the NAVIGATE phase are pi_n's: R_n with the navigate checkpoint's reward
  constants; a leg is an episode (terminated on reaching the region, truncated at kappa_1 or at
  the end of the budget); each mission's legs go to its own single-lane
  :class:`~aoisearch.agents.buffers.SequenceReplay` (so windows hold no other phase's steps) and
  the :class:`~aoisearch.agents.algorithms.ddqn.DDQNLearner` learns from them, acting
  epsilon-greedily;
- steps flown in the EXPLOIT phase are pi_r's: R_e plus the region-coverage bonus on a leg's last
  step (terminated by the kappa_2 rule, truncated at ``exploit_max_steps`` or the budget); they
  form :class:`~aoisearch.agents.algorithms.a2c.Rollout` s of all B missions in which the other
  missions' steps are masked out (``valid`` False), and the
  :class:`~aoisearch.agents.algorithms.a2c.A2CLearner` takes one step per rollout.

Both learners keep their checkpoint's config (from its JSON), with the learning rates scaled
down and, by default, the shaping terms they were trained with (so their value estimates stay
consistent). A leg ends where the controller hands over (or, truncated, where its stall rule
stops the mission); its final observation (bootstrapping a truncated leg) is taken before the
hand-over re-targets m_t. The recurrent state restarts where
:class:`~aoisearch.policies.learned.LearnedSubPolicy` restarts it when flying, so the networks learn
on the sequences they will see.

One round of :func:`~aoisearch.training.driver.run_training` is one batch of full missions (the last
batch may be smaller), so checkpoints fall between missions and ``--resume`` is exact.
:func:`~aoisearch.training.finetune.run.finetune_missions` wraps it: held-out evaluation of the
starting weights, training, ``OUT/navigate.*`` and ``OUT/exploit.*`` (loadable by
``make_policy("adaptive", weights=OUT)``), evaluation of those, ``OUT/mission_report.json``.
The settings live in :mod:`~aoisearch.training.finetune.config`, the per-phase actors, replays and
leg statistics in :mod:`~aoisearch.training.finetune.rollout`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor

from aoisearch.agents.algorithms.a2c import A2CConfig, A2CLearner, Rollout
from aoisearch.agents.algorithms.ddqn import DDQNConfig, DDQNLearner
from aoisearch.agents.checkpoint import (
    Checkpoint,
    load_checkpoint,
    load_rng_tensors,
    rng_tensors,
)
from aoisearch.config import check_int, from_mapping
from aoisearch.envs.config import ExploitEnvConfig, NavigateEnvConfig
from aoisearch.envs.observations import observe_fresh
from aoisearch.envs.rewards import LegReward, Shaping
from aoisearch.errors import CheckpointError, ConfigError
from aoisearch.policies.framework import Phase, RegionController, SubPolicyFn
from aoisearch.sim import NUM_ACTIONS, World, WorldConfig
from aoisearch.sim.world import MapLike
from aoisearch.training.finetune.config import (
    TASKS,
    ControllerFactory,
    MissionTrainConfig,
    check_weights,
)
from aoisearch.training.finetune.rollout import HOVER, LaneReplays, LegStats, PhaseActor
from aoisearch.types import BoolArray, IntArray

NAV, EXP = int(Phase.NAVIGATE), int(Phase.EXPLOIT)
_OLD_COUNTERS = {"_credit": "_unpaid"}  # counters renamed since checkpoints were written


def _jsonable(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for resume comparisons."""
    return json.loads(json.dumps(value, default=str))


class MissionTrainer:
    """Fine-tunes pi_n and pi_r inside full missions (see the module docstring).

    Implements the :class:`~aoisearch.training.driver.Trainer` protocol: one :meth:`step` is one
    step of every mission, one round is one batch of full missions.

    Args:
        config: the fine-tuning settings (and, in ``config.adaptive``, controller and weights).
        maps: training maps (never the test maps).
        episodes: full missions to train in, over all rounds.
        seed: seeds exploration, action sampling and replay sampling.
        controller_factory: builds the controller from the two sub-policy functions (default:
            the ``adaptive`` method's :class:`RegionController`); tests pass scripted ones.
    """

    task = "mission"
    algorithm = "ddqn+a2c"

    def __init__(
        self,
        config: MissionTrainConfig,
        maps: Sequence[MapLike],
        *,
        episodes: int,
        seed: int = 0,
        controller_factory: ControllerFactory | None = None,
    ) -> None:
        check_int("MissionTrainer", "episodes", episodes, 1, 10_000_000)
        check_weights(config.source_weights)
        self.config, self.episodes = config, episodes
        ckpt = {t: load_checkpoint(config.source_weights / t, task=t, num_actions=NUM_ACTIONS)
                for t in TASKS}  # fmt: skip
        self.sources = {t: c.meta for t, c in ckpt.items()}
        nav_meta, exp_meta = self.sources["navigate"], self.sources["exploit"]
        ddqn = DDQNConfig.from_dict(nav_meta["config"])
        a2c = A2CConfig.from_dict(exp_meta["config"])
        self.ddqn_config = dataclasses.replace(
            ddqn, lr=config.navigate_lr or config.lr_scale * ddqn.lr
        )
        self.a2c_config = dataclasses.replace(a2c, lr=config.exploit_lr or config.lr_scale * a2c.lr)
        self.nav_env = from_mapping(NavigateEnvConfig, nav_meta["env"])
        self.exp_env = from_mapping(ExploitEnvConfig, exp_meta["env"])
        self.epsilon = config.epsilon if config.epsilon is not None else ddqn.epsilon_min
        self.update_every = config.navigate_update_every or max(
            ddqn.num_envs * ddqn.train_every // ddqn.updates_per_train, 1
        )
        starts = config.navigate_learning_starts
        self.learning_starts = ddqn.learning_starts if starts is None else starts
        self.ddqn, self.a2c = DDQNLearner(self.ddqn_config), A2CLearner(self.a2c_config)
        try:
            self.ddqn.online.load_state_dict(ckpt["navigate"].weights)
            self.ddqn.target.load_state_dict(ckpt["navigate"].weights)
            self.a2c.model.load_state_dict(ckpt["exploit"].weights)
        except RuntimeError as exc:
            raise CheckpointError(f"weights do not fit their JSON's config: {exc}") from exc
        B = config.num_missions
        world = WorldConfig(budget_steps=config.budget_steps, record_history=False)
        self.world = World(list(maps), B, world)
        nav_net, exp_net = ddqn.network, a2c.network
        layout = self.world.config.state_layout()
        if (nav_net.state_size, exp_net.state_size) != (layout.size, layout.without_offset().size):
            raise CheckpointError(
                f"the networks take {nav_net.state_size} / {exp_net.state_size} state entries; "
                f"this world's camera gives {layout.size} (navigation layout)"
            )
        self.rng = np.random.default_rng(seed)
        self.nav_actor = PhaseActor(
            self.ddqn.online, self.nav_env.ablation, True,
            lambda s, e, h, f: self.ddqn.act(s, e, h, f, self.epsilon, self.rng),
        )  # fmt: skip
        self.exp_actor = PhaseActor(
            self.a2c.model, self.exp_env.ablation, False,
            lambda s, e, h, f: self.a2c.act(s, e, h, f, self.rng),
        )  # fmt: skip
        a = config.adaptive

        def default_factory(nav: SubPolicyFn, exp: SubPolicyFn) -> RegionController:
            return RegionController(
                nav, exp, handover=a.handover, selector=a.selector, name="adaptive",
                regions=a.regions, stop_window=a.stop_window, stop_min_gain=a.stop_min_gain,
            )  # fmt: skip

        factory = controller_factory or default_factory
        self.controller = factory(self.nav_actor, self.exp_actor)
        self.replay = LaneReplays(
            B, config.replay_size or ddqn.buffer_size, nav_net.state_size, nav_net.map_side
        )
        self._stats = LegStats()
        self.rewards = {
            t: LegReward(
                env.reward, env.reward_source, binary_visits=env.ablation.binary_visits,
                shaping=shaping if config.shaping else Shaping(),
            )
            for t, env, shaping in (
                ("navigate", self.nav_env, self.ddqn_config.shaping),
                ("exploit", self.exp_env, self.a2c_config.shaping),
            )
        }  # fmt: skip
        self.env_steps = self.vector_steps = 0
        self.nav_transitions = self.exp_transitions = 0
        self._unpaid = 0  # navigate transitions not yet paid for by a DDQN update
        self.round_missions = 0

    # ------------------------------------------------------------------ protocol
    @property
    def num_updates(self) -> int:
        """Gradient updates of both networks so far."""
        return self.ddqn.num_updates + self.a2c.num_updates

    @property
    def num_envs(self) -> int:
        """Missions flown in the current round."""
        return self.round_missions

    @property
    def collector(self) -> Any:
        """Holds ``stats``: the finished legs since the last log point."""
        return self._stats

    def begin_round(self, seed: int) -> None:
        """Start the next batch of missions (map and seed of each drawn from ``seed``)."""
        B, w = self.config.num_missions, self.world
        k = min(B, self.episodes - self.env_steps // self.config.budget_steps)
        if k < 1:
            raise ConfigError(f"all {self.episodes} missions are flown; nothing left to train")
        rng = np.random.default_rng(seed)
        maps, seeds = rng.integers(w.num_maps, size=k), rng.integers(2**62, size=k)
        w.done[:] = True  # missions past k stay idle in a short last round
        w.reset(seeds, maps, missions=np.arange(k))
        self.round_missions = k
        self.controller.reset(w)
        self.nav_actor.begin(B)
        self.exp_actor.begin(B)
        self._open = np.full(B, -1, dtype=np.int64)  # (B,) phase of the open leg, -1 none
        self._leg_return = np.zeros(B)
        self._leg_length = np.zeros(B, dtype=np.int64)
        self._leg_cov = np.zeros(B)
        self._episode = np.zeros(B, dtype=np.int64)  # (B,) id of the navigate leg
        self._next_episode = 0
        self._pending: dict[str, np.ndarray] | None = None  # last navigate step, flags unknown
        self._rollout: list[dict[str, np.ndarray]] = []
        self._h0 = self.exp_actor.hidden()

    def step(self) -> dict[str, float]:
        """One step of every mission: act, route the transitions, learn; diagnostics."""
        w, ctl = self.world, self.controller
        active = ~w.done
        assert active.any(), "step() after the round's missions ended"
        pre_nav = observe_fresh(w, self.nav_env.ablation, with_offset=True, show_target=True)
        pre_exp = observe_fresh(w, self.exp_env.ablation, with_offset=False, show_target=False)
        t0, legs0 = ctl.legs.steps.copy(), ctl.legs.count.copy()
        target0 = w.target_region.copy()
        h_snap, stopped0 = self.exp_actor.hidden(), ctl.stopped.copy()
        self.nav_actor.clear()
        self.exp_actor.clear()
        actions = ctl.act(w)
        halted = active & ctl.stopped & ~stopped0  # the stall rule ended the mission: truncated
        ended = active & ((ctl.legs.count != legs0) | halted)
        # The end flags are read from what the hand-over did, not from the LegTracker's own
        # (terminated, truncated), so that scripted controllers train too and the flags stay
        # as they were: an exploitation leg stopped by the kappa_2 check on its
        # exploit_max_steps-th step is truncated here (Exploit-v1 says terminated), and a
        # navigation leg stopped by the stall rule on arrival is terminated here.
        arrived = w.current_region == target0
        exp_terminal = (t0 < ctl.handover.exploit_max_steps) & ~halted  # else truncated
        self._end_legs(ended, arrived, exp_terminal, target0, pre_nav)
        nav, exp = self.nav_actor.acted, self.exp_actor.acted
        self._start_legs(nav, exp, w)
        out = self._record(nav, exp, actions, pre_exp, h_snap)
        reward = self._step_world(actions, nav, exp)
        self._leg_return += reward
        self._leg_length += nav | exp
        self.env_steps += int(active.sum())
        self.vector_steps += 1
        if w.done[active].all():
            out.update(self._end_round())
        out.update(self._learn_navigate())
        out["navigate_fraction"] = float(nav.sum() / max(active.sum(), 1))
        return out

    def evaluate(self) -> dict[str, float]:
        """Metrics of the round's training missions at their end (the held-out evaluation is
        :func:`~aoisearch.training.finetune.run.evaluate_adaptive`, run before and after
        training by :func:`~aoisearch.training.finetune.run.finetune_missions`)."""
        k, w = self.round_missions, self.world
        return {
            "aoi_coverage": float(w.aoi_coverage[:k].mean()),
            "flown_coverage": float(w.flown_coverage[:k].mean()),
            "imaged_area": float(w.imaged_area[:k].mean()),
            "missions": float(k),
        }

    # ------------------------------------------------------------------ legs
    def _end_legs(
        self, ended: BoolArray, arrived: BoolArray, exp_terminal: BoolArray,
        regions: IntArray, final_nav: tuple[np.ndarray, np.ndarray],
    ) -> None:  # fmt: skip
        """Close the legs the hand-over (or the budget) ended, with their end flags."""
        nav_end, exp_end = ended & (self._open == NAV), ended & (self._open == EXP)
        self._push_navigate(nav_end, arrived, final_nav)
        if exp_end.any():
            idx = np.flatnonzero(exp_end)
            last = self._rollout[-1]
            last["terminal"][idx] = exp_terminal[idx]
            last["truncated"][idx] = ~exp_terminal[idx]
            bonus = self.rewards["exploit"].end_bonus(self.world, idx, regions[idx])
            last["reward"][idx] += bonus
            self._leg_return[idx] += bonus
        cov = self.world.aoi_coverage
        for task, end, ok in (("navigate", nav_end, arrived), ("exploit", exp_end, exp_terminal)):
            if end.any():
                self._stats.add(
                    task, self._leg_return[end], self._leg_length[end], ok[end],
                    cov[end] - self._leg_cov[end],
                )  # fmt: skip
        self._open[ended] = -1

    def _start_legs(self, nav: BoolArray, exp: BoolArray, w: World) -> None:
        for phase, acting in ((NAV, nav), (EXP, exp)):
            new = acting & (self._open != phase)
            self._open[new] = phase
            self._leg_return[new], self._leg_length[new] = 0.0, 0
            self._leg_cov[new] = w.aoi_coverage[new]
            if phase == NAV and new.any():
                n = int(new.sum())
                self._episode[new] = np.arange(self._next_episode, self._next_episode + n)
                self._next_episode += n

    def _push_navigate(
        self, ended: BoolArray, arrived: BoolArray, final: tuple[np.ndarray, np.ndarray]
    ) -> None:
        """Store the last navigate step of every mission, then the final observation of each
        ended leg (an invalid step, as an autoreset step of the vector envs)."""
        p = self._pending
        if p is None:
            return
        idx = p["lanes"]
        end = ended[idx]
        rows = {k: v for k, v in p.items() if k != "lanes"}
        rows["terminal"], rows["truncated"] = end & arrived[idx], end & ~arrived[idx]
        self.replay.push(idx, rows)
        fin = idx[end]
        if fin.size:
            n = fin.size
            self.replay.push(fin, {
                "state": final[0][fin], "ego": final[1][fin], "first": np.zeros(n, np.bool_),
                "episode": self._episode[fin], "action": np.full(n, HOVER, np.int64),
                "reward": np.zeros(n, np.float32), "terminal": np.zeros(n, np.bool_),
                "truncated": np.zeros(n, np.bool_), "valid": np.zeros(n, np.bool_),
            })  # fmt: skip
        self.nav_transitions += idx.size
        self._unpaid += idx.size
        self._pending = None

    def _record(
        self, nav: BoolArray, exp: BoolArray, actions: IntArray,
        pre_exp: tuple[np.ndarray, np.ndarray], h_snap: tuple[Tensor, Tensor],
    ) -> dict[str, float]:  # fmt: skip
        """Keep this step's navigate transitions pending and append its rollout entry."""
        out: dict[str, float] = {}
        if nav.any():
            idx, a = np.flatnonzero(nav), self.nav_actor
            assert a.state is not None and a.ego is not None
            self._pending = {
                "lanes": idx, "state": a.state[idx], "ego": a.ego[idx], "first": a.first[idx],
                "episode": self._episode[idx], "action": actions[idx],
                "reward": np.zeros(idx.size, np.float32), "valid": np.ones(idx.size, np.bool_),
            }  # fmt: skip
        a, B = self.exp_actor, exp.shape[0]
        state, ego = pre_exp  # other missions keep the pre-hand-over view: a final observation
        if exp.any():
            assert a.state is not None and a.ego is not None
            state = np.where(exp[:, None], a.state, state)
            ego = np.where(exp[:, None, None], a.ego, ego)
        if not self._rollout:
            self._h0 = h_snap
        self._rollout.append({
            "state": state, "ego": ego, "first": a.first & exp,
            "action": np.where(exp, actions, HOVER), "reward": np.zeros(B, np.float32),
            "terminal": np.zeros(B, np.bool_), "truncated": np.zeros(B, np.bool_),
            "valid": exp.copy(),
        })  # fmt: skip
        if len(self._rollout) == self.a2c_config.rollout_steps + 1:
            out.update(self._learn_exploit())
            self._rollout = self._rollout[-1:]
            self._h0 = h_snap
        return out

    def _step_world(self, actions: IntArray, nav: BoolArray, exp: BoolArray) -> np.ndarray:
        """Step the world; (B,) reward of every mission (R_n or R_e of its phase, 0 if idle)."""
        w, nav_reward, exp_reward = self.world, self.rewards["navigate"], self.rewards["exploit"]
        nav_reward.before(w)
        exp_reward.before(w)
        info = w.step(actions)
        r_nav, r_exp = nav_reward.after(w, info), exp_reward.after(w, info)
        reward = np.where(nav, r_nav, np.where(exp, r_exp, 0.0))
        if self._pending is not None:
            self._pending["reward"] = reward[self._pending["lanes"]].astype(np.float32)
        self._rollout[-1]["reward"] = np.where(exp, reward, 0.0).astype(np.float32)
        return reward

    def _end_round(self) -> dict[str, float]:
        """The budget is spent: close every open leg, learn from the last partial rollout."""
        w = self.world
        final_nav = observe_fresh(w, self.nav_env.ablation, with_offset=True, show_target=True)
        state, ego = observe_fresh(w, self.exp_env.ablation, with_offset=False, show_target=False)
        open_ = self._open >= 0
        arrived = w.current_region == w.target_region
        self._end_legs(open_, arrived, np.zeros_like(open_), w.target_region, final_nav)
        B = open_.shape[0]
        self._rollout.append({
            "state": state, "ego": ego, "first": np.zeros(B, np.bool_),
            "action": np.full(B, HOVER, np.int64), "reward": np.zeros(B, np.float32),
            "terminal": np.zeros(B, np.bool_), "truncated": np.zeros(B, np.bool_),
            "valid": np.zeros(B, np.bool_),
        })  # fmt: skip
        out = self._learn_exploit()
        self._rollout = []
        return out

    # ------------------------------------------------------------------ learning
    def _learn_exploit(self) -> dict[str, float]:
        """One A2C step on the rollout (its last entry only gives the bootstrap observation)."""
        steps, last = self._rollout[:-1], self._rollout[-1]
        valid = np.stack([e["valid"] for e in steps], axis=1)
        if not valid.any():
            return {}

        def seq(name: str, bootstrap: bool = False) -> Tensor:
            rows = [e[name] for e in steps] + ([last[name]] if bootstrap else [])
            return torch.from_numpy(np.stack(rows, axis=1))

        rollout = Rollout(
            state=seq("state", True), ego=seq("ego", True), first=seq("first", True),
            action=seq("action"), reward=seq("reward"), terminal=seq("terminal"),
            truncated=seq("truncated"), valid=torch.from_numpy(valid),
            hidden=(self._h0[0].clone(), self._h0[1].clone()),
        )  # fmt: skip
        self.exp_transitions += int(valid.sum())
        info = self.a2c.update(rollout)
        return {f"exploit_{k}": v for k, v in info.items()}

    def _learn_navigate(self) -> dict[str, float]:
        """The DDQN updates this step's navigate transitions paid for."""
        c, out = self.ddqn_config, {}
        while self._unpaid >= self.update_every:
            self._unpaid -= self.update_every
            if self.nav_transitions < self.learning_starts:
                continue
            batch = self.replay.sample(c.batch_size, c.seq_len, c.burn_in, self.rng)
            if batch is not None:
                out = {f"navigate_{k}": v for k, v in self.ddqn.update(batch).items()}
        return out

    # ------------------------------------------------------------------ checkpoints
    def weights(self) -> dict[str, Tensor]:
        """Both networks, their names prefixed ``navigate.`` and ``exploit.``."""
        nets = {"navigate": self.ddqn.online, "exploit": self.a2c.model}
        return {f"{t}.{k}": v for t, net in nets.items() for k, v in net.state_dict().items()}

    def meta(self) -> dict[str, Any]:
        """Checkpoint description; ``config`` must match for a resume."""
        nets = {"navigate": self.ddqn_config.network, "exploit": self.a2c_config.network}
        config = {
            "finetune": dataclasses.asdict(self.config), "source": str(self.config.source_weights),
            "ddqn": self.ddqn_config.to_dict(), "a2c": self.a2c_config.to_dict(),
            "epsilon": self.epsilon, "navigate_update_every": self.update_every,
            "navigate_learning_starts": self.learning_starts,
        }  # fmt: skip
        return _jsonable({
            "task": self.task, "algorithm": self.algorithm, "head": "navigate+exploit",
            "network": {t: n.to_dict() for t, n in nets.items()},
            "state_size": {t: n.state_size for t, n in nets.items()},
            "map_side": {t: n.map_side for t, n in nets.items()},
            "num_actions": NUM_ACTIONS, "config": config, "episodes": self.episodes,
        })  # fmt: skip

    def train_state(self) -> dict[str, Tensor]:
        """Optimizers, target network, replays, RNGs and counters (at a round boundary)."""
        out = {f"navigate.{k}": v for k, v in self.ddqn.train_state().items()}
        out.update({f"exploit.{k}": v for k, v in self.a2c.train_state().items()})
        out.update({f"replay.{k}": v for k, v in self.replay.state_dict().items()})
        out.update(rng_tensors(self.rng, "rng"))
        for name in ("env_steps", "vector_steps", "nav_transitions", "exp_transitions", "_unpaid"):
            out[f"counter.{name}"] = torch.tensor(getattr(self, name), dtype=torch.int64)
        return out

    def load(self, checkpoint: Checkpoint) -> None:
        """Restore a checkpoint written by :meth:`train_state`."""
        state, weights = checkpoint.state, checkpoint.weights
        if state is None:
            raise ConfigError("resuming needs a checkpoint with training state")

        def part(tensors: dict[str, Tensor], head: str) -> dict[str, Tensor]:
            return {k[len(head) :]: v for k, v in tensors.items() if k.startswith(head)}

        self.ddqn.load_train_state(part(weights, "navigate."), part(state, "navigate."))
        self.a2c.load_train_state(part(weights, "exploit."), part(state, "exploit."))
        self.replay.load_state_dict(part(state, "replay."))
        load_rng_tensors(self.rng, state, "rng")
        for name, value in part(state, "counter.").items():
            setattr(self, _OLD_COUNTERS.get(name, name), int(value))
