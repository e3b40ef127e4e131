"""RoboPlus Motion (.mtn) files: read, play back as a gait, write.

- ``read``: parsing a .mtn file into pages (``read_motion``, ``parse_motion``).
- ``dropin``: the steering set written into the stock walking pages of a motion file.

May import: ``evogait.transfer`` (calibration, playback table, errors), ``steer`` (the
gait set, for ``dropin``), ``robot``, ``gait``, ``units``, ``userfile``, ``atomic``,
``outputs``. Never ``live``, ``cm530`` or ``cli``.
"""
