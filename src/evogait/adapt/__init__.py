"""Fitting a gait to one robot, and choosing on the robot among the results.

``deadtime`` (each servo's trajectory sent earlier by its own extra dead time),
``ranges`` (what a trial on an identified robot draws: the residual variation and the
identification's uncertainty), ``search`` (the adaptation's run config and budget),
``session`` (``evogait adapt``'s folder, manifest and resume), ``results`` and
``finish`` (scoring the result and writing the adapted gait, the candidate set and a
steering set), ``candidates`` (the candidate-set format) and ``choose`` (the Bayesian
choice among candidates from trials on the robot).

May import: ``evolve``, ``evaluate``, ``robust``, ``score``, ``sim``, ``steer``,
``gait``, ``robot``, the base; never ``live`` or ``cli`` (``live.trials`` imports
``choose`` and ``candidates``).
"""
