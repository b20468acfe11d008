"""Temporal-difference targets as pure tensor functions: n-step double DQN and GAE."""

from __future__ import annotations

import torch
from torch import Tensor


def n_step_double_dqn_targets(
    q_online: Tensor,
    q_target: Tensor,
    reward: Tensor,
    terminal: Tensor,
    truncated: Tensor,
    gamma: float,
    n: int,
) -> Tensor:
    """n-step double-DQN targets of every transition of a batch of windows.

    For transition j the sum runs over ``m = min(n, L - j, steps to the episode's end)``
    rewards, then bootstraps from observation j + m (none after a termination):
    ``sum_i gamma^i r_{j+i} + gamma^m (1 - terminal) Q_target(o_{j+m}, argmax Q_online(o_{j+m}))``.

    Args:
        q_online: (N, L + 1, A) online Q-values of the window's observations.
        q_target: (N, L + 1, A) target-network Q-values of the same observations.
        reward, terminal, truncated: (N, L) per transition.
        gamma: discount factor.
        n: the most rewards summed.

    Returns:
        (N, L) targets.
    """
    N, L = reward.shape
    ended = (terminal | truncated).bool()
    pos = torch.arange(L)
    total = torch.zeros_like(reward)
    count = torch.zeros(N, L, dtype=torch.long)
    alive = torch.ones(N, L, dtype=torch.bool)
    for i in range(n):
        t = pos + i
        inside = (t < L).expand(N, L)
        tc = t.clamp(max=L - 1)
        step = alive & inside
        total = total + step.to(reward.dtype) * gamma**i * reward[:, tc]
        count = count + step.long()
        alive = step & ~ended[:, tc]
    boot = pos[None, :] + count  # (N, L) index of the bootstrap observation
    last = (boot - 1).clamp(min=0)
    no_boot = terminal.bool().gather(1, last)
    best = q_online.argmax(-1, keepdim=True)  # (N, L+1, 1) double DQN: online picks
    value = q_target.gather(2, best).squeeze(-1).gather(1, boot)  # target values, (N, L)
    discount = torch.pow(torch.full_like(total, gamma), count.to(total.dtype))
    return total + discount * (~no_boot).to(total.dtype) * value


def gae(
    reward: Tensor,
    value: Tensor,
    terminal: Tensor,
    truncated: Tensor,
    valid: Tensor,
    gamma: float,
    lam: float,
) -> tuple[Tensor, Tensor]:
    """Generalised advantage estimates and returns of a (T, B) rollout.

    ``value`` is (T + 1, B): the value of every observation, the last one the bootstrap. A
    terminated step does not bootstrap; a truncated one bootstraps from its final observation's
    value (stored as the next observation). Invalid steps (autoreset) get zero advantage and cut
    the recursion, as do episode ends.

    Returns:
        advantages (T, B) and returns = advantages + values (T, B).
    """
    T = reward.shape[0]
    not_terminal = (~terminal.bool()).to(value.dtype)
    cont = (~(terminal.bool() | truncated.bool())).to(value.dtype)
    valid_f = valid.to(value.dtype)
    adv = torch.zeros_like(reward, dtype=value.dtype)
    running = torch.zeros_like(value[0])
    for t in range(T - 1, -1, -1):
        delta = reward[t] + gamma * not_terminal[t] * value[t + 1] - value[t]
        running = (delta + gamma * lam * cont[t] * running) * valid_f[t]
        adv[t] = running
    return adv, adv + value[:-1] * valid_f
