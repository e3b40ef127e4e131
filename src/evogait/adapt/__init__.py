"""Fitting a gait to one robot: dead-time compensation (deadtime), the trials an
adaptation meets around an identified robot (ranges), the adaptation search (search),
its candidate set (candidates) and the choice among candidates on the robot (choose).

May import: ``evolve``, ``robust``, ``identify``, ``sim``, ``gait``, ``robot``,
``transfer``, the base; never ``live`` or ``cli`` (``live.trials`` imports this).
"""
