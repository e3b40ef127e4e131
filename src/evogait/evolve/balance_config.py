"""``[balance]`` of a run: the gyro balance law every rollout plays, and whether its gains
evolve.
"""

from __future__ import annotations

from pydantic import Field

from evogait.balance.config import BalanceConfig
from evogait.balance.law import MAX_GAIN


class RunBalanceConfig(BalanceConfig):
    """``[balance]`` of a run: the law every rollout plays (nominal and robust variants,
    on the CPU backends; warp refuses it), and whether its gains evolve.

    With ``evolve`` the four gains (``balance.law.GAIN_NAMES``) are genes appended to the
    representation's genome (``evolve.balance_genes``), each in 0..``gain_max`` ticks per
    count, starting from this section's gains; the best gait files carry the evolved
    gains as ``meta.balance``. ``search.representation = "gains"`` tunes the four gains
    alone for the fixed start gait (with strategy 'cmaes'), in the same range; such a run
    plays balance whatever ``enabled`` says (its genomes are gains).
    """

    evolve: bool = False
    """Append the four gains to the genome (needs ``enabled``)."""
    gain_max: float = Field(0.5, gt=0, le=MAX_GAIN)
    """Largest evolved or tuned gain in ticks per count: each gain gene maps linearly
    from 0..1023 onto 0..gain_max (0.5: the hand-picked set that falls on most variants)."""

    def law(self, enabled: bool | None = None) -> BalanceConfig:
        """The law's settings alone (what a gait file's ``meta.balance`` holds);
        ``enabled`` given: with it instead of this section's."""
        data = {k: getattr(self, k) for k in BalanceConfig.model_fields}
        if enabled is not None:
            data["enabled"] = enabled
        return BalanceConfig.model_validate(data)
