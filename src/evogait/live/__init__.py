"""The live robot over a USB2Dynamixel/U2D2 bus (``dynamixel-sdk``, Protocol 1.0).

- ``bus``: the ``Bus``: port, packets, bounded timeouts, register reads and writes.
- ``steering``: ``evogait drive``: steering a gait set live from the keyboard.
- ``recorder``: ``evogait record``: playback plus reads between goal rows; the step test.
- ``stop``: Ctrl-C and SIGTERM as a stop request for playback.

May import: ``evogait.transfer`` (calibration, playback table, errors), ``recording``,
``steer``, ``robot``, ``gait``, ``units``, ``errors``. Never ``motionfile``, ``cm530`` or
``cli``; nothing outside ``cli`` imports this package.
"""
