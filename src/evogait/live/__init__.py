"""The live robot over a USB2Dynamixel/U2D2 bus (``dynamixel-sdk``, Protocol 1.0).

- ``bus``: the ``Bus``: port, packets, bounded timeouts, register reads and writes.
- ``registers``: the AX-12 control table addresses and status error bits.
- ``health``: every servo read back within ``HEALTH_INTERVAL_S`` while a gait plays.
- ``play``: ``evogait play``: preflight, ramp to the first pose, playback, torque off.
- ``recorder``: ``evogait record``: playback plus reads between goal rows; the step test.
- ``calibrate``: ``evogait calibrate``: every servo's test on the stand, one recording each.
- ``trials``: ``evogait trials``: candidates played on the floor, the operator's distances.
- ``steering``: ``evogait drive``: steering a gait set live from the keyboard.
- ``stop``: Ctrl-C and SIGTERM as a stop request for playback.
- ``errors``: bus settings, port, servo, lost-connection and interrupted-playback errors.

May import: ``evogait.transfer`` (calibration, playback table, errors), ``recording``,
``servotest``, ``steer``, ``robot``, ``gait``, ``units``, ``errors``, and of ``adapt``
only ``choose`` and ``candidates`` (the trials). Never ``motionfile``, ``cm530`` or
``cli``; nothing outside ``cli`` imports this package.
"""
