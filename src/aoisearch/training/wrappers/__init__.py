"""Training-only vector-env wrappers: reward shaping and random navigation targets."""
