"""RoboPlus Motion (.mtn) files: read, play back as a gait, write.

- ``format``: the format's constants and bounds, its pages (``MotionPage``,
  ``MotionFile``) and the slots of a robot's servos.
- ``read``: parsing a .mtn file into checked pages (``read_motion``, ``parse_motion``).
- ``to_gait``: the played motion of a page range, as keyframes or as a gait (``import``).
- ``write``: a gait written as a .mtn file (``export --format mtn``).
- ``dropin``: the steering set written into the stock walking pages of a motion file.
- ``errors``: ``MotionFileError``.

May import: ``evogait.transfer`` (calibration, playback table, errors), ``steer`` (the
gait set, for ``dropin``), ``robot``, ``gait``, ``units``, ``userfile``, ``atomic``,
``outputs``, ``errors``. Never ``live``, ``cm530`` or ``cli``.
"""
