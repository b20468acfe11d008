"""Training-only vector-env wrappers: random navigation targets (the reward shaping terms are
:class:`aoisearch.envs.rewards.Shaping`, computed by the environments)."""
