"""Driving: steering sets, transitions between gaits, drive plans and goal seeking.

``gaitset``: which gait plays each of the six steering ``ROLES`` (built-in, the stock
pages of a user's motion file, or a TOML set). ``timeline``: gaits end to end with the
generated transitions between them (ramps within the speed cap, fades about a gait's
mean pose), a ``GaitLike`` the simulator plays. ``plan``: a drive plan, a sequence of
(gait, cycles or seconds), compiled to a timeline.

May import: ``sim``, ``robust``, ``metrics``, ``robot``, ``gait``, ``transfer`` and the
base (``errors``, ``userfile``); ``motionfile`` only inside ``gaitset.stock_set`` (stock
``.mtn`` pages); never ``live``, ``cm530``, ``evolve``, ``cli``.
"""

from evogait.steer.gaitset import (
    BUILTIN_ROLES,
    ROLES,
    STOCK_BLOCKS,
    GaitSet,
    builtin_set,
    load_set,
    stock_set,
)
from evogait.steer.timeline import Timeline, mean_pose, ready_pose, speed_cap_rad_s

__all__ = [
    "BUILTIN_ROLES",
    "ROLES",
    "STOCK_BLOCKS",
    "GaitSet",
    "Timeline",
    "builtin_set",
    "load_set",
    "mean_pose",
    "ready_pose",
    "speed_cap_rad_s",
    "stock_set",
]
