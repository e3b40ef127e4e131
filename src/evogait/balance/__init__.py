"""Gyro balance: the GS-12 rate feedback to the leg servos that Robotis' walkers apply.

``law``: the pure integer law (offsets in ticks from ADC counts), mirrored by the CM-530
C code. ``config``: ``BalanceConfig``, the ``[balance]`` section and a gait file's
``meta.balance``. ``loop``: the law closed around the simulated gyro
(``evogait.sim.gyro``) in a rollout.

May import: ``robot``, ``gait``, ``sim`` (``loop`` only) and the base (``errors``,
``checks``, ``section``, ``userfile``); never ``evolve``, ``live``, ``cli``.
"""

from evogait.balance.config import (
    BalanceConfig,
    BalanceError,
    balance_for,
    balance_of_meta,
    gait_balance,
    load_balance,
    parse_balance,
)
from evogait.balance.law import (
    BALANCE_IDS,
    CHANNELS,
    GAIN_NAMES,
    GROUPS,
    SIGNS,
    FixedLaw,
    LawState,
    gyro_present,
    rest_value,
    step,
)

__all__ = [
    "BALANCE_IDS",
    "CHANNELS",
    "GAIN_NAMES",
    "GROUPS",
    "SIGNS",
    "BalanceConfig",
    "BalanceError",
    "FixedLaw",
    "LawState",
    "balance_for",
    "balance_of_meta",
    "gait_balance",
    "gyro_present",
    "load_balance",
    "parse_balance",
    "rest_value",
    "step",
]
