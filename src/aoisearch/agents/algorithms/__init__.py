"""One learning algorithm per file (CleanRL-style: config, learner and update in one module).

- :mod:`~aoisearch.agents.algorithms.ddqn` — recurrent double DQN with n-step targets (pi_n);
- :mod:`~aoisearch.agents.algorithms.a2c` — recurrent advantage actor-critic (pi_r);
- :mod:`~aoisearch.agents.algorithms.rnd` — random network distillation (the curiosity baseline);
- :mod:`~aoisearch.agents.algorithms.td` — the TD targets and GAE they share.
"""
