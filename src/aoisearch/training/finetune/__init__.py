"""Joint fine-tuning of pi_n and pi_r on whole missions flown by the region controller.

- :mod:`~aoisearch.training.finetune.config` — the settings and the controller factory;
- :mod:`~aoisearch.training.finetune.rollout` — per-phase acting and recording (replays, leg stats);
- :mod:`~aoisearch.training.finetune.trainer` — the trainer (one world step, the updates);
- :mod:`~aoisearch.training.finetune.run` — the driver (:func:`finetune_missions`).
"""
