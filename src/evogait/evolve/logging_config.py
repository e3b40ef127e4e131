"""``[logging]`` of a run: where its rows go besides ``metrics.jsonl`` (never a result)."""

from __future__ import annotations

from evogait.section import Section


class LoggingConfig(Section):
    """``[logging]``: where a run's rows go besides ``metrics.jsonl`` (never a result).

    ``metrics.jsonl`` is always written and stays the reference; these are extra views.
    """

    tensorboard: bool = False
    """Also write each generation's row and each stage best's figure as TensorBoard
    events into RUN/tensorboard/ (tensorboardX; ``tensorboard --logdir`` shows them)."""
